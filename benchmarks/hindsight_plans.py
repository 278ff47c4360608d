"""How much a domain's reward leaves to learn: the best "wait, then go" plan per seed, chosen in hindsight.

For each env seed 1000, 1001, ... it plays the open-loop plans "action
``--wait`` for k steps, then ``--go`` until the episode ends" for k = 0 ..
``--max-wait`` and keeps the best return. Their mean is an upper bound for
this plan family only, and no policy could reach it without seeing the
future; it shows whether waiting can pay at all. The same plans with one k for
every seed are printed too: that is what a policy that ignores the traffic
could get.

With ``--gamma`` the plans are compared by their discounted return
sum_t gamma^t r_t instead, the value a learner with that discount maximises:
it shows whether waiting pays at all under that discount.

    python benchmarks/hindsight_plans.py --config configs/intersection.yaml --wait 0 --go 2
    python benchmarks/hindsight_plans.py --config configs/intersection.yaml --wait 0 --go 2 --gamma 0.8
    python benchmarks/hindsight_plans.py --config configs/intersection.yaml --wait 0 --go 2 \
        --set domain.options.neighbour_vehicles_connected_lanes=true
"""

from __future__ import annotations

import argparse

import numpy as np

from learning_curve import SCORING_SEEDS, add_overrides, load_run, play, schedule  # benchmarks/


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--wait", type=int, required=True, help="the action played while waiting")
    ap.add_argument("--go", type=int, required=True, help="the action played afterwards")
    ap.add_argument("--max-wait", type=int, default=6)
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--gamma", type=float, default=1.0, help="discount of the returns compared")
    add_overrides(ap)
    args = ap.parse_args()
    if not 0.0 < args.gamma <= 1.0:
        ap.error(f"--gamma must be in (0, 1], got {args.gamma}")
    env = load_run(ap, args.config, args.set).domain.build().make_env()
    seeds = range(SCORING_SEEDS, SCORING_SEEDS + args.episodes)
    # results[k][i]: (return, crashed) of plan k on seed i
    results = [[play(schedule(args.wait, args.go, k), env, s, args.gamma)[::2] for s in seeds]
               for k in range(args.max_wait + 1)]
    name = "return" if args.gamma == 1.0 else f"return discounted by {args.gamma}"
    print(f"mean {name}:")
    for k, row in enumerate(results):
        print(f"wait {k} for every seed: {np.mean([r for r, _ in row]):.2f}, {sum(c for _, c in row)} crashes")
    best = [max((results[k][i] for k in range(len(results))), key=lambda rc: rc[0]) for i in range(len(seeds))]
    waited = sum(max(range(len(results)), key=lambda k: results[k][i][0]) > 0 for i in range(len(seeds)))
    print(f"best wait per seed (hindsight): {np.mean([r for r, _ in best]):.2f}, "
          f"{sum(c for _, c in best)} crashes of {len(seeds)}; waiting is best on {waited} seeds")


if __name__ == "__main__":
    main()
