"""``python -m tests.golden --update``: record the digests of every scenario file anew."""

import sys

from tests.golden import update

if sys.argv[1:] != ["--update"]:
    sys.exit("usage: python -m tests.golden --update")
update()
