"""The config specs of the materials shipped with breakmat, one module each
(:mod:`breakmat.registry`)."""
