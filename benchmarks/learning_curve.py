"""How far a training config learns, without tests: RLlib alone, with the greedy policy scored as it goes.

Builds the config's RLlib algorithm exactly as ``pifuzz train`` does (same
env, callbacks and seed; C stays empty, so no bug-state starts), calls
``algo.train()`` ``--iterations`` times and prints, per iteration, the env
steps, RLlib's ``episode_return_mean`` (stochastic actions) and mean episode
length. Every ``--every`` iterations it also plays the greedy policy (what the
oracle tests) for ``--episodes`` episodes on env seeds 1000, 1001, ... and
prints their mean return with its standard error (±sem), their mean length,
and the share of episodes that ended in a crash (``info["crashed"]``: the
traffic domains; ``n/a`` for envs that report none). With ``--stochastic``
it also plays the policy's sampled actions (what ``pifuzz test --stochastic``
tests; seeded by the run seed) on the same seeds.

``--constants`` scores each constant action of a Discrete action space on the
same seeds instead, without training: the baselines a learned policy must beat.
``--checkpoint`` scores the greedy policy of a saved run instead (an RLlib or
``pifuzz train`` checkpoint), and also counts the episodes that ran to the env's
step limit (a LunarLander lander that hovers).

    python benchmarks/learning_curve.py --config configs/intersection.yaml --iterations 100 --every 10 \
        --set train.hyperparameters.gamma=0.95
    python benchmarks/learning_curve.py --config configs/highway.yaml --constants
    python benchmarks/learning_curve.py --config configs/lunar-lander.yaml --episodes 20 \
        --checkpoint RUN/checkpoints/iteration_000072
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import numpy as np

from pifuzz_rllib.config import load_config
from pifuzz_rllib.errors import PifuzzError
from pifuzz_rllib.ray_session import start_ray
from pifuzz_rllib.rllib_policy import build_policy, snapshot_from_algorithm
from pifuzz_rllib.training import algorithm_config, register_training_env


SCORING_SEEDS = 1000  # episode i is scored from env seed 1000 + i


def play_from(policy, env, obs, gamma: float = 1.0) -> tuple[float, int, bool | None]:
    """(return discounted by ``gamma``, length, crashed) of ``policy`` (a batch of observations ->
    actions) from the env's current state, whose observation is ``obs``, to the episode's end.
    ``crashed`` is None for an env that reports no ``info["crashed"]``."""
    done, total, steps, info = False, 0.0, 0, {}
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs[None])[0])
        total, steps, done = total + gamma**steps * reward, steps + 1, terminated or truncated
    return total, steps, None if info.get("crashed") is None else bool(info["crashed"])


def play(policy, env, seed: int, gamma: float = 1.0) -> tuple[float, int, bool | None]:
    """``play_from`` reset ``seed``: one whole episode."""
    return play_from(policy, env, env.reset(seed=seed)[0], gamma)


def schedule(first: int, then: int, k: int = 1):
    """A policy for one episode: action ``first`` for ``k`` steps, then ``then``."""
    step = itertools.count()
    return lambda obs: np.full(len(obs), first if next(step) < k else then)


def score(policy, env, episodes: int) -> tuple[float, float, float, int | None]:
    """(mean return, its standard error, mean length, crashes) of ``policy`` over ``episodes`` episodes on
    seeds 1000, 1001, ..."""
    return summary(scored_episodes(policy, env, episodes))


def scored_episodes(policy, env, episodes: int) -> list[tuple[float, int, bool | None]]:
    """``play`` on seeds 1000, 1001, ...: (return, length, crashed) of each episode."""
    return [play(policy, env, SCORING_SEEDS + i) for i in range(episodes)]


def summary(results: list[tuple[float, int, bool | None]]) -> tuple[float, float, float, int | None]:
    """(mean return, its standard error, mean length, crashes) of played episodes; crashes is None for an env
    that reports none."""
    returns, lengths, crashed = zip(*results)
    episodes = len(results)
    crashes = None if all(c is None for c in crashed) else sum(bool(c) for c in crashed)
    sem = float(np.std(returns, ddof=1) / np.sqrt(episodes)) if episodes > 1 else np.nan
    return float(np.mean(returns)), sem, float(np.mean(lengths)), crashes


def out_of(crashes: int | None, episodes: int) -> str:
    """``crashes/episodes``, or ``n/a`` for an env that reports no crashes."""
    return "n/a" if crashes is None else f"{crashes}/{episodes}"


def overrides(items: list[str] | tuple[str, ...]) -> dict:
    """``--set KEY=JSON ...`` as ``load_config``'s overrides."""
    settings = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise PifuzzError(f"--set {item!r}: expected KEY=JSON")
        try:
            settings[key] = json.loads(value)
        except json.JSONDecodeError as e:
            raise PifuzzError(f"--set {item!r}: the value is not JSON ({e.msg})") from None
    return settings


def add_overrides(ap: argparse.ArgumentParser) -> None:
    """The ``--set KEY=JSON ...`` argument of the benchmarks here."""
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=JSON",
                    help="config overrides, e.g. train.hyperparameters.gamma=0.95")


def load_run(ap: argparse.ArgumentParser, config: str, items: list[str] | tuple[str, ...] = ()):
    """The run config with ``--set`` overrides; bad input exits with one line (code 2)."""
    try:
        return load_config(config, **overrides(items))
    except PifuzzError as e:
        ap.exit(2, f"{ap.prog}: {e}\n")


def score_checkpoint(path: str, env, episodes: int) -> None:
    """Print the greedy policy's score on the scoring seeds, with the episodes that reached the step limit."""
    from pifuzz_rllib.rllib_policy import load_checkpoint

    policy = build_policy(load_checkpoint(path, env.observation_space, env.action_space), env.action_space)
    results = scored_episodes(policy, env, episodes)
    mean_return, sem, mean_length, crashes = summary(results)
    lengths = [n for _, n, _ in results]
    limit = env.spec.max_episode_steps if env.spec is not None else None
    at_limit = f"{sum(n == limit for n in lengths)}/{episodes}" if limit else "-"
    print("greedy", round(mean_return, 2), f"±{sem:.2f}", "len", round(mean_length, 1), "at the step limit", at_limit,
          "crashes", out_of(crashes, episodes), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--every", type=int, default=10, help="score the greedy policy every N iterations")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--constants", action="store_true", help="score each constant action instead; no training")
    ap.add_argument("--stochastic", action="store_true", help="also score the sampled policy on the same seeds")
    ap.add_argument("--checkpoint", help="score this checkpoint's greedy policy instead; no training")
    add_overrides(ap)
    args = ap.parse_args()
    run = load_run(ap, args.config, args.set)
    domain = run.domain.build()
    env = domain.make_env()
    if args.constants:
        if not hasattr(env.action_space, "n"):
            ap.error(f"--constants needs a Discrete action space; {run.domain.name} has {env.action_space}")
        for action in range(env.action_space.n):
            mean_return, sem, mean_length, crashes = score(lambda obs: np.full(len(obs), action), env, args.episodes)
            print("action", action, round(mean_return, 2), f"±{sem:.2f}", round(mean_length, 1),
                  out_of(crashes, args.episodes), flush=True)
        return
    if args.checkpoint:
        try:
            score_checkpoint(args.checkpoint, env, args.episodes)
        except PifuzzError as e:
            ap.exit(2, f"{ap.prog}: {e}\n")
        return
    start_ray(num_cpus=2)
    algo = algorithm_config(run, register_training_env(domain, run.seed)).build_algo()
    start = time.perf_counter()
    header = "iteration env_steps return_mean len_mean [greedy return ±sem len crashes [sampled ...]] seconds"
    print(header, flush=True)
    for i in range(1, args.iterations + 1):
        runners = algo.train().get("env_runners", {})
        line = [i, runners.get("num_env_steps_sampled_lifetime"), round(runners.get("episode_return_mean", np.nan), 3),
                round(runners.get("episode_len_mean", np.nan), 1)]
        if i % args.every == 0 or i == args.iterations:
            snapshot = snapshot_from_algorithm(algo)
            for label, greedy in [("greedy", True)] + [("sampled", False)] * args.stochastic:
                policy = build_policy(snapshot, env.action_space, greedy=greedy, seed=run.seed)
                mean_return, sem, mean_length, crashes = score(policy, env, args.episodes)
                line += [label, round(mean_return, 2), f"±{sem:.2f}", round(mean_length, 1),
                         out_of(crashes, args.episodes)]
        print(*line, round(time.perf_counter() - start), flush=True)
    algo.stop()


if __name__ == "__main__":
    main()
