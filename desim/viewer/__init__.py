"""The run viewer: one self-contained HTML page per run folder (``desim view``).

:func:`write_page` gathers what a run folder holds (:func:`desim.viewer.data.page_data`)
and writes one HTML file with Plotly's script, the viewer's script
(``viewer.js``) and the run's data inlined: it opens from disk with no server and
no network access, and can be mailed. Plotly (the ``plotly`` package, which ships
``plotly.min.js``) is imported here only, so the simulation never loads it.
"""

from __future__ import annotations

import json
import os
import re
from importlib import resources
from pathlib import Path
from typing import Any

from desim.atomic import write_bytes
from desim.viewer.data import page_data


def _plotly_js() -> str:
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def _json_for_script(obj: Any) -> str:
    """JSON text safe inside a ``<script>`` element (no ``</`` or ``<!--`` in it)."""
    text = json.dumps(obj, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")


def render_page(data: dict[str, Any]) -> str:
    """The page's HTML for :func:`~desim.viewer.data.page_data`'s ``data``.

    Parameters
    ----------
    data : dict
        What :func:`~desim.viewer.data.page_data` returns.

    Returns
    -------
    str
        A complete HTML document; every script and all data inlined.
    """
    here = resources.files("desim.viewer")
    template = here.joinpath("page.html").read_text(encoding="utf-8")
    script = here.joinpath("viewer.js").read_text(encoding="utf-8")
    title = str(data.get("name", "run")).replace("&", "&amp;").replace("<", "&lt;")
    parts = {"TITLE": title, "PLOTLY": _plotly_js(), "DATA": _json_for_script(data),
             "VIEWER": script}
    # one pass over the template: the inserted texts are not searched again
    return re.sub(r"__(TITLE|PLOTLY|DATA|VIEWER)__", lambda m: parts[m.group(1)], template)


def write_page(run_dir: str | os.PathLike[str], out: str | os.PathLike[str] | None = None,
               **limits: int) -> Path:
    """Write the viewer page of a run folder.

    Parameters
    ----------
    run_dir : path-like
        A run folder.
    out : path-like, optional
        HTML file to write (default ``RUN_DIR/view.html``); written atomically.
    **limits : int
        ``max_samples``, ``max_trace_rows``, ``max_messages`` of
        :func:`~desim.viewer.data.page_data`.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    RunFolderError
        When a file of the run folder is missing or unreadable (the message names it).
    """
    data = page_data(run_dir, **limits)
    dest = Path(out) if out is not None else Path(run_dir) / "view.html"
    write_bytes(dest, render_page(data).encode("utf-8"))
    return dest


__all__ = ["render_page", "write_page"]
