"""How a candidate is evaluated, each rule once.

objective       FlockObjective: candidates x trials of a registered env, maximised
envspec         env_settings: a registered env's validated settings
batch           trial states and the candidate-major candidates x trials tiling
task            a batch of independent flocks and its outcome (`simulate_batch`)
backends        where the flocks of a batch run (local, process pool; ray_backend: Ray)
heldout         a recommendation re-evaluated on held-out seeds
weight_stats    per-rank statistics of one weight vector (`flock-opt evaluate`)
plain_callable  the objective as a plain callable (value, batch, seed stream)
stats           the dropped-sample rule, mean / SEM, the 95% intervals
"""
