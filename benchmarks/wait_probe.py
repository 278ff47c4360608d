"""Does the observation tell when waiting pays? One step of policy improvement over always "go", learned from it.

From every state that the constant policy "``--go``" visits on env seeds 2000,
2001, ... it restores the state exactly (the same RNG, so the same future
traffic), plays "``--wait`` once, then ``--go``" and records the advantage
A = G(wait, then go) - G(go) of the (undiscounted) returns-to-go. A small MLP
regresses A on the observation, which estimates E[A | observation] (the future
traffic is not in it). The improved policy waits when the estimate is positive:
one step of rollout-based policy improvement over always "go". Both are then
scored on env seeds 1000, 1001, ... (``benchmarks/learning_curve.py``'s scoring
seeds). The last fifth of the episodes is held out to choose the epochs and
check the fit; a class-balanced classifier of A > 0 is fitted there too, and
its AUC says how well the observation ranks the states where waiting pays.

If the improved policy beats always "go", the observation holds when to wait,
and a learner that settles on always "go" failed to find it; if not, a single
observation does not show it.

    python benchmarks/wait_probe.py --config configs/intersection.yaml --wait 0 --go 2 --episodes 1000 \
        --data wait-advantages.parquet [--set domain.options.observe_intentions=true]
"""

from __future__ import annotations

import argparse
import copy
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache, partial
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch

from pifuzz_rllib.config import load_config
from pifuzz_rllib.errors import PifuzzError
from pifuzz_rllib.files import read_parquet, write_parquet

from learning_curve import add_overrides, load_run, overrides, play_from, schedule, score  # benchmarks/

# --data: the advantages collected, so the fit can be redone without the rollouts
DATA_SCHEMA = pa.schema([("episode", pa.int64()), ("observation", pa.list_(pa.float32())),
                         ("advantage", pa.float64())])


def returns_to_go(rewards: list[float]) -> np.ndarray:
    """G_t = sum of the rewards from step t on, for every t."""
    return np.cumsum(np.asarray(rewards, dtype=np.float64)[::-1])[::-1]


@lru_cache(maxsize=1)
def domain_and_env(config: str, settings: tuple[str, ...] = ()):
    """The config's domain (with ``--set`` overrides) and one env of it, made once per process."""
    domain = load_config(config, **overrides(settings)).domain.build()
    return domain, domain.make_env()


def advantages(config: str, settings: tuple[str, ...], wait: int, go: int,
               seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(observations, A) at every step of the "go" episode from reset ``seed``."""
    domain, env = domain_and_env(config, settings)
    obs, _ = env.reset(seed=seed)
    states, observations, rewards, done = [], [], [], False
    while not done:
        states.append(domain.snapshot(env))
        observations.append(np.asarray(obs, dtype=np.float32).ravel())
        obs, reward, terminated, truncated, _ = env.step(go)
        rewards.append(reward)
        done = terminated or truncated
    g_go = returns_to_go(rewards)
    replayed = play_from(schedule(go, go), env, domain.restore(env, states[0]))[0]
    if not np.isclose(replayed, g_go[0]):
        raise RuntimeError(f"seed {seed}: the restored episode returned {replayed}, the original {g_go[0]}")
    g_wait = [play_from(schedule(wait, go), env, domain.restore(env, s))[0] for s in states]
    return np.stack(observations), np.asarray(g_wait) - g_go


def fit(x: np.ndarray, y: np.ndarray, epochs: int, seed: int, x_val: np.ndarray | None = None,
        y_val: np.ndarray | None = None, classify: bool = False) -> tuple[torch.nn.Module, int, float]:
    """An MLP fitted to ``x`` by full-batch Adam, the epoch count it was kept at and its validation loss.

    It regresses ``y`` (mean squared error) or, with ``classify``, classifies ``y > 0`` (cross-entropy
    with the positives weighted up to balance the classes; the validation loss is then 1 - AUC). With
    validation data it is kept at the epoch (a multiple of 10) of the lowest validation loss.
    """
    torch.manual_seed(seed)
    model = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 128), torch.nn.ReLU(),
                                torch.nn.Linear(128, 128), torch.nn.ReLU(), torch.nn.Linear(128, 1))
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-4)
    xt = torch.as_tensor(x)
    if classify:
        yt = torch.as_tensor(y > 0, dtype=torch.float32)[:, None]
        weight = torch.as_tensor(float(np.sum(y <= 0)) / max(float(np.sum(y > 0)), 1.0))
        loss_fn = partial(torch.nn.functional.binary_cross_entropy_with_logits, pos_weight=weight)
    else:
        yt = torch.as_tensor(y, dtype=torch.float32)[:, None]
        loss_fn = torch.nn.functional.mse_loss
    best = (copy.deepcopy(model.state_dict()), 0, np.inf)
    for epoch in range(1, epochs + 1):
        optimiser.zero_grad()
        loss_fn(model(xt), yt).backward()
        optimiser.step()
        if x_val is not None and epoch % 10 == 0:
            out = predict(model, x_val)
            val = 1.0 - rank_auc(out, y_val > 0) if classify else float(np.mean((out - y_val) ** 2))
            if val < best[2]:
                best = (copy.deepcopy(model.state_dict()), epoch, val)
    if x_val is None:
        return model.eval(), epochs, np.nan
    model.load_state_dict(best[0])
    return model.eval(), best[1], best[2]


def rank_auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """The probability that a random positive row scores above a random negative one (ties count half)."""
    pos, neg = scores[positive], scores[~positive]
    return float(np.mean(pos[:, None] > neg[None, :]) + 0.5 * np.mean(pos[:, None] == neg[None, :]))


def predict(model: torch.nn.Module, x: np.ndarray) -> np.ndarray:
    """The model's estimate of A for each row of ``x``."""
    with torch.no_grad():
        return model(torch.as_tensor(x, dtype=torch.float32)).numpy()[:, 0]


def improvement_parser(description: str) -> argparse.ArgumentParser:
    """The arguments of the improvement probes here: config, the two actions, workers, overrides."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--config", required=True)
    ap.add_argument("--wait", type=int, required=True, help="the action that waits")
    ap.add_argument("--go", type=int, required=True, help="the constant action improved on")
    ap.add_argument("--workers", type=int, default=2)
    add_overrides(ap)
    return ap


def main() -> None:
    ap = improvement_parser(__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=1000, help="episodes of data, on env seeds 2000, 2001, ...")
    ap.add_argument("--score-episodes", type=int, default=200)
    ap.add_argument("--epochs", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0, help="the MLP's seed")
    ap.add_argument("--data", help="Parquet file of the advantages: read if it exists, else written")
    args = ap.parse_args()
    if args.episodes < 10 or args.score_episodes < 2:
        ap.error("--episodes must be at least 10 and --score-episodes at least 2")
    load_run(ap, args.config, args.set)  # bad input: one line, before any rollout

    if args.data and Path(args.data).exists():
        try:
            table = read_parquet(args.data, DATA_SCHEMA)
        except PifuzzError as e:
            ap.exit(2, f"{ap.prog}: {e}\n")
        episode, advantage = table["episode"].to_numpy(), table["advantage"].to_numpy()
        observations = np.stack(table["observation"].to_numpy(zero_copy_only=False)).astype(np.float32)
        width = int(np.prod(domain_and_env(args.config, tuple(args.set))[1].observation_space.shape))
        if observations.shape[1] != width:
            ap.exit(2, f"{ap.prog}: {args.data}: observations of {observations.shape[1]} values, but this config's "
                       f"env observes {width}; pass the --set that wrote the file\n")
        data = [(observations[episode == e], advantage[episode == e]) for e in np.unique(episode)]
        print(f"read {args.data}: {len(data)} episodes (--episodes is ignored)")
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            data = list(pool.map(partial(advantages, args.config, tuple(args.set), args.wait, args.go),
                                 range(2000, 2000 + args.episodes)))
        if args.data:
            write_parquet(args.data, pa.table({
                "episode": np.concatenate([np.full(len(a), i) for i, (_, a) in enumerate(data)]),
                "observation": list(np.concatenate([o for o, _ in data])),
                "advantage": np.concatenate([a for _, a in data])}, schema=DATA_SCHEMA))
    # the last fifth of the episodes is held out: the epochs are chosen on it, and the fit checked
    split = len(data) - len(data) // 5
    x, y = (np.concatenate(part) for part in zip(*data[:split]))
    x_out, y_out = (np.concatenate(part) for part in zip(*data[split:]))
    y_all = np.concatenate([y, y_out])
    print(f"{len(y_all)} states from {len(data)} episodes; waiting once pays on {np.mean(y_all > 0):.1%} "
          f"of them (mean A {np.mean(y_all):.2f})")

    model, epochs, mse = fit(x, y, args.epochs, args.seed, x_out, y_out)
    held = predict(model, x_out)
    gain = float(np.mean(np.where(held > 0, y_out, 0.0)))
    print(f"held-out states, at the best of {args.epochs} epochs ({epochs}): mean squared error {mse:.3f} against "
          f"{np.mean((y_out - np.mean(y)) ** 2):.3f} for the training mean; waits on {np.mean(held > 0):.1%}, "
          f"sign right on {np.mean((held > 0) == (y_out > 0)):.1%}, mean gain of its waits per state {gain:.3f} "
          f"(the hindsight best {np.mean(np.maximum(y_out, 0)):.3f})")
    # how much the observation tells at all: rank the states where waiting pays, balanced classes
    _, epochs_c, loss = fit(x, y, args.epochs, args.seed, x_out, y_out, classify=True)
    steps = np.concatenate([np.arange(len(a)) for _, a in data[split:]])
    print(f"a classifier of A > 0 ranks the held-out states with an AUC of {1 - loss:.3f} at epoch {epochs_c} "
          f"(the step index alone, earlier first: {rank_auc(-steps.astype(float), y_out > 0):.3f})")

    improved, _, _ = fit(np.concatenate([x, x_out]), y_all, max(epochs, 10), args.seed)
    env = domain_and_env(args.config, tuple(args.set))[1]
    for name, policy in [("always go", lambda obs: np.full(len(obs), args.go)),
                         ("improved", lambda obs: np.where(predict(improved, obs.reshape(len(obs), -1)) > 0,
                                                           args.wait, args.go))]:
        mean, sem, _, crashes = score(policy, env, args.score_episodes)
        print(f"{name}: {mean:.2f} ± {sem:.2f}, {crashes} crashes of {args.score_episodes}")


if __name__ == "__main__":
    main()
