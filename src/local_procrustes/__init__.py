"""local-procrustes: transfer robot models between robots with Local Procrustes Analysis.

The public API: the mapping estimators :class:`Procrustes` (linear PA) and
:class:`LocalProcrustes` (LPA), the model learner :class:`LWPR`, and
:func:`load` for any saved model. Robots, datasets, the transfer pipeline and
the paper's experiments live in their own sub-modules.
"""

from importlib import import_module

__version__ = "0.1.0"

__all__ = ["LWPR", "LocalProcrustes", "Procrustes", "__version__", "load"]

# Heavier pieces (numba-compiled LWPR, the GMM machinery) load on first use so
# that `import local_procrustes` stays quick.
_LAZY = {
    "Procrustes": ("local_procrustes.procrustes", "Procrustes"),
    "LocalProcrustes": ("local_procrustes.local", "LocalProcrustes"),
    "LWPR": ("local_procrustes.models", "LWPR"),
    "load": ("local_procrustes.io", "load"),
}


def __getattr__(name):
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'local_procrustes' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
