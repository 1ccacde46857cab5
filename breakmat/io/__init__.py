"""Input and output: TOML config sections (:mod:`breakmat.io.toml`), sieve and measurement CSV
files (:mod:`breakmat.io.csvdata`), the schemas of ``breakmat point`` and ``breakmat calibrate``
(:mod:`breakmat.io.pointconfig`) and the ``[material]`` / ``[gradation]`` keys of the Shen & Liu
model (:mod:`breakmat.models.shen_liu_2019.spec`). numpy and :mod:`tomllib` only."""
