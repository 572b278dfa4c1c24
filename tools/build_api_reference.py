"""Build the API reference from the numpydoc docstrings with pdoc; any warning fails the build.

Usage: ``python tools/build_api_reference.py [OUT]`` (``docs/api`` by default).
The package's face (``active_airbag``) and every pipeline module are
documented; open ``OUT/index.html``.
"""

from __future__ import annotations

import pkgutil
import sys
import warnings
from pathlib import Path

import pdoc
import pdoc.render


def modules() -> list[str]:
    """The package's face and every public module under it (none whose name starts with ``_``).

    A module that shares its name with a name in its package's ``__all__``
    (``injury.hic`` beside the function ``hic``) pdoc adds with the package.
    """
    import importlib

    import active_airbag

    found = ["active_airbag"]
    for info in pkgutil.walk_packages(active_airbag.__path__, "active_airbag."):
        parent, _, leaf = info.name.rpartition(".")
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        if leaf in getattr(importlib.import_module(parent), "__all__", ()):
            continue
        found.append(info.name)
    return found


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path("docs/api")
    pdoc.render.configure(docformat="numpy", show_source=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pdoc.pdoc(*modules(), output_directory=out)
    for w in caught:
        print(f"api reference: {w.message}", file=sys.stderr)
    if caught:
        return 1
    print(f"api reference: {out / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
