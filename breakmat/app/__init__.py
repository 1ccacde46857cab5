"""The application layer: the ``breakmat`` command (:mod:`breakmat.app.cli`), its point runs
(:mod:`breakmat.app.point`), figures (:mod:`breakmat.app.plots`, the paper's figures in
:mod:`breakmat.app.figures`) and parameter sweeps (:mod:`breakmat.app.sweep`)."""
