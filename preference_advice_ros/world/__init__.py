"""The foraging arena of the paper's case study; pybullet lives behind the seam in `physics.py`.

- `arena`: `ForagingArena` (reset / step / metrics / snapshot / close), `ROBOT_TYPES`,
  `n_states`, `n_actions`, `StepResult`, `RunMetrics`, `Snapshot`.
- `config`: `ArenaConfig`, the parameters (defaults = `config/arena.yaml`).
- `layout`: random placement from a seed, explicit scenes (`Layout`), reachability.
- `state`: the discrete state and its bijection onto 0 .. 624,999 (pure Python).
- `physics`: the only module importing pybullet.
- `env`: a PettingZoo `ParallelEnv` adapter; `render`: Fig. 1 pictures and run GIFs;
  `bench`: `preference-advice bench world`.

Nothing is imported here, so `world.state` works without pybullet or numpy.
"""
