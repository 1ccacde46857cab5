"""The material of an FE problem's config: built by its registry spec, its initial fields per
point from the config's layers (:mod:`breakmat.registry`); with ``[[region]]`` tables one
material per region, joined in a :class:`fem.regions.RegionMaterial`."""

from __future__ import annotations

import numpy as np

from breakmat import registry

from .mesh import layer_index
from .regions import RegionMaterial

__all__ = ["element_regions", "layer_fields", "make_material"]


def make_material(cfg, seating: str = "k0"):
    """Material and initial state (leading shape (nelems, nqp)) for a config and a mesh.

    Returns ``(material, init)`` with ``init(mesh, shape) -> state``: each point starts from
    the initial fields of its layer (:func:`layer_fields`), seated by the material's spec
    (``seating``: ``"k0"``, an oedometric state, or ``"isotropic"``). With regions
    (``cfg.regions``) each region's points start from its own fields, seated by its own
    material's spec.
    """
    if cfg.regions:
        return _region_material(cfg, seating)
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


def element_regions(cfg, mesh) -> np.ndarray:
    """The index into ``cfg.regions`` of each element, (nelems,): by the mesh file's physical
    surfaces (:func:`fem.meshfile.region_index`: disjoint, covering the mesh) or by the
    regions' z_top (:func:`fem.mesh.layer_index`); a region of no element is refused."""
    regions = cfg.regions
    if regions[0].group:
        from .meshfile import region_index

        idx = region_index(mesh, [r.group for r in regions], source=repr(cfg.mesh_file))
    else:
        idx = layer_index(mesh, [r.z_top for r in regions])
    counts = np.bincount(idx, minlength=len(regions))
    for r, n in zip(regions, counts, strict=True):
        if n == 0:
            where = f"group {r.group!r}" if r.group else f"z_top {r.z_top!r} m"
            raise ValueError(
                f"region {r.name!r} ({where}) has no element of the mesh: no element's "
                "centroid lies in it (refine the mesh, or move z_top)"
            )
    return idx


def _region_material(cfg, seating: str):
    """The :class:`RegionMaterial` of ``cfg.regions`` and its ``init(mesh, shape)``."""
    specs = [registry.get(r.model) for r in cfg.regions]
    mats = [s.build(r.material, layout="axisymmetric") for s, r in zip(specs, cfg.regions, strict=True)]
    mat = RegionMaterial(mats, [r.name for r in cfg.regions])

    def init(mesh, shape):
        region = np.broadcast_to(element_regions(cfg, mesh)[:, None], shape)
        counts = np.bincount(region.ravel(), minlength=len(mats))
        states = [
            spec.initial_state(m, r.material, (int(n),), r.fields, seating=seating)
            for spec, m, r, n in zip(specs, mats, cfg.regions, counts, strict=True)
        ]
        return mat.compose(region, states)

    return mat, init
