"""An example desim plugin: the avoidance law ``veer`` and the behaviour ``orbit``.

Installed (``pip install examples/plugin``), both are found by name through
the entry points in ``pyproject.toml``; without installing, a scenario names
them as ``"desim_example.laws:Veer"`` and ``"desim_example.behaviours:Orbit"``
with ``src/`` on ``PYTHONPATH``.
"""
