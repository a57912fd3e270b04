"""Benchmarks, printed beside the paper's numbers (Table 2).

    python -m lbcx.cli.bench [opt] [sim] [mpc] [--days N] [--programs tou rtp pc] [--lookaheads 3 6 12 24 36 48]

Every time is measured on this machine, one process, unless a column says
workers.  The ``machine`` rows time a fixed workload (:func:`reference_s`)
before and after the sections: a shared machine's speed drifts by tens of
percent from hour to hour, so compare two tables through their references.
Targets (issue tracker, 2-core machine, single worker): OPT <= 0.5 s per day;
MPC K=48 <= 2 s and K=12 <= 0.6 s per day; MPC-C K=48 <= 1.5 s.

* ``opt``: OPT per day with one IPOPT start (the default) and with the best of
  three, each also with the days spread over two workers (wall time per day);
  IPOPT iterations and the mean cost of each variant.
* ``sim``: simulator throughput in day-steps per second (31 days x 288 steps).
* ``mpc``: MPC (FATROP; ``--mpc mpc-ipopt`` adds it on IPOPT) and MPC-C per-day
  test time for each lookahead and program, per-solve median and 95th
  percentile, the solver's own reported time over the solve's wall time
  (MPC-C: Clarabel's update and solve), iterations per solve, failures,
  one-off build time (MPC: including compiling its functions to C when
  ``data/compiled/`` does not hold them yet), and the relative error vs OPT on the same days (the
  paper's Figure 7).  ``--repeats N`` runs each cell N times: the median per-day time and its range.
* ``dpc``: DPC trained on TOU with K=3 on the training days, its checkpoint chosen on
  the validation days: seconds per gradient step (8 days x 288 steps, one thread; target a
  third of 0.8 s), training wall time, the learning curve (cost vs episodes and
  seconds), test relative error vs OPT on August (target: within 2%), seconds until the
  validation cost came within 2% of OPT's on the validation days, online time per day;
  ``--seeds N`` trains N seeds and adds their mean and 95% interval.
* ``mpccl``: MPC-CL layer time per call (forward, backward) at each ``--mpccl-lookaheads`` K
  (default 3, 6, 12), the projected epoch time, a training run (``--mpccl-epochs``, default the trainer's) with its
  learning curve, the training's peak resident memory, its test error (of the checkpoint
  chosen on the validation days, and of the last epoch's, which nothing chose) beside OPT's,
  MPC-C's and MPC's at the same K and at K=48 (targets, K=12: training <= 1,200 s, within
  1% of MPC K=48, >= 15% below MPC K=12; K=48: peak memory <= 8 GB); ``--seeds N`` as for
  ``dpc``.
* ``parallel``: a DPC run alone (TOU K=3, ``--parallel-epochs`` epochs) beside a two-job grid of
  the same runs (``run.py -m seed=...``, the default launcher), two plain runs started side by side
  as from two terminals (together, and the second 10 s later), and the grid with each job forced to
  as many threads as the machine has cores: wall time of each command (of the longer run, side by
  side), training seconds per epoch of each run, and the wall time over the run's alone (target:
  <= 1.25), interleaved ``--repeats`` times.
* ``rlc``: env steps per second of one environment alone, of the trainer's batch of days alone, of
  RLlib's sampling and of PPO end to end (target: >= 5,000), interleaved; then PPO on TOU K=3 with
  the trainer's defaults (budget, plateau stop), tested once on August with the policy best on the
  validation days, which is what ``run.py`` tests (target: within 10% of OPT in <= 900 s), with
  the seconds until the validation cost came within 10% of OPT's; ``--seeds N`` trains N seeds one
  after the other and adds the mean and 95% interval.
  ``--first-seed S`` starts the seeds of all three learner sections at S.
* ``identify``: the ROM identified from 7 and 24 July days of RBC operation on each of five
  buildings per mismatch level (mid, high), read by sensors with 0.2 K noise, by the open-loop
  simulation error and by one-step least squares: the 24-hour open-loop RMSE per zone on the
  validation week against the true temperatures (target <= 0.1 K), the nominal model's, and the
  seconds per fit.
* ``energyplus``: August under the building's own controls on EnergyPlus (``plant=energyplus
  controller=native``), lockstep at 5-minute steps, wall seconds (target: <= 10 s), beside the same
  month of the ROM plant, interleaved ``--repeats`` times.
"""
