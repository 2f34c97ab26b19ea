"""The examples in the network package's docstrings run."""

import doctest
import importlib
import pkgutil

import pytest

import desim.network

MODULES = sorted(m.name for m in pkgutil.iter_modules(desim.network.__path__, "network."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
