"""Simulation studies: the paper's (its section 6) and our own, run in parallel (issues 7, 18).

- `studies`: the registry (study name -> module) and `build_study(name)`.
- one module per study, holding its runs and its report: `table6`, `num_points` (n),
  `lambda_step` (lambda), `concavity`, `isg_vs_linear` (isg-vs-linear), `random_targets`
  (random-targets, with the pure generator `target_generator`).
- `base`: what the study modules share (`Study`, `RunMaker`, the paper's settings).
- `reporting`: shared report helpers (tables, figures, compact JSON, the paper sections).
- `report`: `write_study` and the `all` index.
- `pool`: `RunSpec` (a run as plain strings) and `Runner` (in process, a local process pool or
  Ray), results in submission order, a failing run recorded as outcome "error".
- `optimality`: the best e_mean any gripper poses reach through the plant's equilibria.
- `cli`: `dlo-drake reproduce --study STUDY [--out DIR] [--workers K] [--backend local|ray]`.
"""
