"""A prototype of issue 17's one-model decoder, kept with its measured results.

Not part of hallsnap: a research prototype, run by ``benchmarks/prototype_decoder_eval.py``
(its table is in ``benchmarks/README.md``), kept so that the next attempt starts from it.

- :mod:`.lattice`: positions every ``cell_m`` along the hallways; states are a position and
  a facing; moves, turns and U-turns between them (the map's marking does not matter).
- :mod:`.pieces`: the log cut into straight pieces of its dead-reckoned track (RDP).
- :mod:`.viterbi`: the most probable walk on and off the map: every hypothesis carries a
  Gaussian heading state (offset, residual drift, left and right turn-scale excess) that
  each piece on the map updates (Kalman); points off the map persist without a cap, pay
  per metre (more far from the map), and come back near where their dead reckoning puts
  them; optional ground-truth guidance to score the true walk under the model.
- :mod:`.heading`: the heading offset along a walk with its causes, by a Kalman smoother.
- :mod:`.em`: hard EM (decode, M step, decode again).
- :mod:`.place`: a pose per sample.
"""
