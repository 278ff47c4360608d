"""Can a policy that does not see the future beat always "go"? One step of rollout policy improvement.

At every step of an episode it restores the env's current state exactly into a
scratch env, with the dynamics' RNG reseeded: the future traffic is sampled
afresh, not the episode's own. From there it plays ``--rollouts`` M pairs of
rollouts to the end, "``--go``" throughout and "``--wait`` once, then ``--go``",
the i-th of both with the same reseed (common random numbers), and waits when
the mean advantage is positive. That is one step of policy improvement over
always "go" with a perfect model and the full state (every vehicle, its route
and driver; more than the observation shows), but no knowledge of the future
spawns. It and always "go" are played on env seeds 1000, 1001, ...
(``benchmarks/learning_curve.py``'s scoring seeds), and their paired difference
is printed with its standard error.

If it beats always "go", the state holds when to wait and one step of
improvement finds it; ``benchmarks/wait_probe.py`` asks the same of the
observation, with the episode's own future.

    python benchmarks/rollout_policy.py --config configs/intersection.yaml --wait 0 --go 2 --rollouts 8
"""

from __future__ import annotations

import itertools
import time
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache, partial

import numpy as np
from tqdm import tqdm

from learning_curve import SCORING_SEEDS, load_run, play, play_from, schedule  # benchmarks/
from wait_probe import domain_and_env, improvement_parser


@lru_cache(maxsize=1)
def scratch_env(config: str, settings: tuple[str, ...]):
    """A second env of the config's domain, for the rollouts, once per process."""
    return domain_and_env(config, settings)[0].make_env()


def estimated_advantage(domain, scratch, state, wait: int, go: int, seeds) -> float:
    """Mean over ``seeds`` of G(wait once, then go) - G(go) from ``state``, each pair reseeded alike."""
    return float(np.mean([play_from(schedule(wait, go), scratch, domain.restore(scratch, state, seed=int(s)))[0]
                          - play_from(schedule(go, go), scratch, domain.restore(scratch, state, seed=int(s)))[0]
                          for s in seeds]))


def episode(config: str, settings: tuple[str, ...], wait: int, go: int, rollouts: int,
            seed: int) -> tuple[float, bool, float, bool, int, int]:
    """(return, crashed) of always ``go`` and of the rollout policy from reset ``seed``, and the rollout
    policy's waits and steps."""
    (domain, env), scratch = domain_and_env(config, settings), scratch_env(config, settings)
    go_return, _, go_crashed = play(schedule(go, go), env, seed)
    step, waits = itertools.count(), []

    def improved(obs: np.ndarray) -> np.ndarray:
        seeds = np.random.SeedSequence([seed, next(step)]).generate_state(rollouts)
        waits.append(estimated_advantage(domain, scratch, domain.snapshot(env), wait, go, seeds) > 0)
        return np.full(len(obs), wait if waits[-1] else go)

    rp_return, steps, rp_crashed = play(improved, env, seed)
    if not any(waits) and (rp_return, rp_crashed) != (go_return, go_crashed):
        raise RuntimeError(f"seed {seed}: never waiting returned {rp_return}, always go {go_return}")
    return go_return, go_crashed, rp_return, rp_crashed, sum(waits), steps


def main() -> None:
    ap = improvement_parser(__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=8, help="M: rollout pairs per decision")
    ap.add_argument("--episodes", type=int, default=100, help="scored on env seeds 1000, 1001, ...")
    args = ap.parse_args()
    if args.rollouts < 1 or args.episodes < 2:
        ap.error("--rollouts must be at least 1 and --episodes at least 2")
    load_run(ap, args.config, args.set)  # bad input: one line, before any rollout

    start = time.perf_counter()
    work = partial(episode, args.config, tuple(args.set), args.wait, args.go, args.rollouts)
    seeds = range(SCORING_SEEDS, SCORING_SEEDS + args.episodes)
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(tqdm(pool.map(work, seeds), total=args.episodes, desc="episodes"))
    go_return, go_crashed, rp_return, rp_crashed, waits, steps = (np.asarray(c) for c in zip(*rows))
    sem = lambda x: float(np.std(x, ddof=1) / np.sqrt(len(x)))  # noqa: E731
    print(f"{args.episodes} episodes, {args.rollouts} rollout pairs a decision, "
          f"{time.perf_counter() - start:.0f} s on {args.workers} workers")
    print(f"always go: {go_return.mean():.2f} ± {sem(go_return):.2f}, {go_crashed.sum()} crashes")
    print(f"rollout policy: {rp_return.mean():.2f} ± {sem(rp_return):.2f}, {rp_crashed.sum()} crashes, "
          f"waits on {waits.sum() / steps.sum():.1%} of its {steps.sum()} steps")
    diff = rp_return - go_return
    print(f"paired difference: {diff.mean():+.2f} ± {sem(diff):.2f}")


if __name__ == "__main__":
    main()
