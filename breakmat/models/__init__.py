"""The materials shipped with breakmat, one module or package each.

The registry (:data:`breakmat.registry.BUILTIN`) imports a model on first use; nothing outside
this folder, the application layer and the tests names a model.
"""
