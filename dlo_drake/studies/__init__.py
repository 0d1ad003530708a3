"""Reproductions of the paper's simulation studies, run in parallel (issue 7).

- `pool`: `RunSpec` (a run as plain strings) and `Runner` (in process, a local process pool or
  Ray), results in submission order, a failing run recorded as outcome "error".
- `studies`: `build_study(name)` for table6, n, lambda, concavity and isg-vs-linear.
- `optimality`: the best e_mean any gripper poses reach through the plant's equilibria.
- `report`: figures and markdown beside the paper's numbers.
- `cli`: `dlo-drake reproduce --study STUDY [--out DIR] [--workers K] [--backend local|ray]`.
"""
