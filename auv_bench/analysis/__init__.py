"""Analyses of the controller and the vehicle behind the documentation's claims: the sampled-data
limit of the kernel law (:mod:`auv_bench.analysis.sampled_data`) and the sweep of the number of
centres to 10⁶ (:mod:`auv_bench.analysis.center_sweep`). Their command lines are
``scripts/sampled_data_limit.py`` and ``scripts/sweep_centers.py``."""
