"""The material of an FE problem's config: built by its registry spec, its initial fields per
point from the config's layers (:mod:`breakmat.registry`)."""

from __future__ import annotations

import numpy as np

from breakmat import registry

from .mesh import layer_index

__all__ = ["layer_fields", "make_material"]


def make_material(cfg, seating: str = "k0"):
    """Material and initial state (leading shape (nelems, nqp)) for a config and a mesh.

    Returns ``(material, init)`` with ``init(mesh, shape) -> state``: each point starts from
    the initial fields of its layer (:func:`layer_fields`), seated by the material's spec
    (``seating``: ``"k0"``, an oedometric state, or ``"isotropic"``).
    """
    spec = registry.get(cfg.model)
    mat = spec.build(cfg.material, layout="axisymmetric")

    def init(mesh, shape):
        fields = layer_fields(cfg, mesh, shape)
        return spec.initial_state(mat, cfg.material, shape, fields, seating=seating)

    return mat, init


def layer_fields(cfg, mesh, shape) -> dict[str, np.ndarray]:
    """Per-point initial fields of the layers (e.g. lam_min and D), each of ``shape`` =
    (nelems, nqp)."""
    idx = layer_index(mesh, [layer.z_top for layer in cfg.layers])
    out = {}
    for name in cfg.layers[0].fields:
        v = np.array([layer.fields[name] for layer in cfg.layers])[idx]
        out[name] = np.broadcast_to(v[:, None], shape).copy()
    return out
