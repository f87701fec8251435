"""The root folder of a flexbeam clone -- not the package (that is src/flexbeam).

Why this file exists: with the clone in a folder named ``flexbeam`` and Python started in the
folder that contains it (``~/flexbeam`` cloned, Python run in ``~``), ``import flexbeam`` finds
this folder first (the working directory comes first on ``sys.path``).  Without this file Python
imports it as an empty namespace package (``module 'flexbeam' has no attribute 'simulate'``);
with it the import is redirected to the package's source in ``src/flexbeam``, the code an
editable install runs anyway.  Imported under any other name (pytest imports the root folder of
a clone named differently as a package) it does nothing.  tests/test_install.py checks it.
"""

import os as _os

if __name__ == "flexbeam":
    _src = _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "src", "flexbeam")
    __path__ = [_src]
    __file__ = _os.path.join(_src, "__init__.py")
    with open(__file__, "rb") as _fh:
        exec(compile(_fh.read(), __file__, "exec"))
    del _fh, _src
