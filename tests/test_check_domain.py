"""``pifuzz check-domain``: the built-in domains pass it, and plugins with a planted defect fail the right check."""

from __future__ import annotations

from pathlib import Path

import domain_plugins
import pytest
from domain_plugins import Corridor, DropsLastAction, HarderRelax, MountainCarHigherGoal, SaysItsRunsRepeat, pump, right

from pifuzz_rllib.cli import main
from pifuzz_rllib.core import domains
from pifuzz_rllib.io.domain_check import CHECKS, check_domain

PLUGINS = Path(domain_plugins.__file__)
# (states, walk depth, equal actions after a restore): the traffic domains take 20-40 ms a step.
SMALL = {"highway": (2, 3, 5), "intersection": (2, 3, 5), "bipedal": (2, 10, 50)}


def verdicts(checks) -> dict[str, bool]:
    return {c.name: c.passed for c in checks}


@pytest.mark.parametrize(
    "name", ["goto-object", "dynamic-obstacles", "lunar-lander", "bipedal", "intersection", "highway"]
)
def test_every_built_in_domain_passes(name):
    states, depth, steps = SMALL.get(name, (4, 20, 50))
    checks = check_domain(domains.get(name), states=states, depth=depth, steps=steps)
    assert [c.name for c in checks] == list(CHECKS)
    assert all(c.passed for c in checks), [c.line() for c in checks if not c.passed]


def test_a_replay_domain_passes():
    assert all(verdicts(check_domain(Corridor(), states=6)).values())


def test_a_restore_that_drops_the_last_action_fails_the_restore_check():
    checks = check_domain(DropsLastAction(), states=6)
    assert not verdicts(checks)["restore"]
    assert "state at depth" in checks[0].detail


def test_a_domain_whose_runs_differ_by_their_seed_fails_the_restore_check_if_it_says_they_repeat():
    checks = check_domain(SaysItsRunsRepeat(), states=6)
    assert not verdicts(checks)["restore"]
    assert "says random_after_restore = False, but restores with seed=" in checks[0].detail
    assert verdicts(check_domain(Corridor(), states=6))["restore"]  # the same domain, saying its runs differ


def test_a_relaxation_that_makes_the_task_harder_fails_the_relax_check():
    checks = check_domain(HarderRelax(), states=6, policy=right, policy_name="right")
    v = verdicts(checks)
    assert not v["relax"] and v["restore"] and v["records"]
    relax = next(c for c in checks if c.name == "relax")
    assert "success from s, timeout from s'" in relax.detail


def test_a_relaxation_that_lowers_the_return_of_solved_runs_fails_the_relax_check():
    # MountainCar with its goal raised: success from s and from s' in every run, the return lower from s' in each
    checks = check_domain(MountainCarHigherGoal(), states=12, policy=pump, policy_name="pump")
    v = verdicts(checks)
    assert not v["relax"] and v["restore"] and v["records"] and v["outcomes"]
    relax = next(c for c in checks if c.name == "relax")
    assert "ends no worse than from s in 12 of 12 runs" in relax.detail
    assert "of the 12 runs solved from s, the return from s' is at least as high in 0" in relax.detail


def test_lunar_lander_passes_with_its_reference_heuristic_whose_landings_from_s_prime_score_higher():
    from pifuzz_rllib.core.policies import batched
    from pifuzz_rllib.examples.heuristics import lunar_lander

    checks = check_domain(domains.get("lunar-lander"), states=4, depth=20, policy=batched(lunar_lander))
    relax = next(c for c in checks if c.name == "relax")
    assert relax.passed and "of the 4 runs solved from s, the return from s' is at least as high in 4" in relax.detail


def test_a_relaxation_that_changes_its_input_fails_the_relax_check():
    class Impure(Corridor):
        def relax(self, state, rng):
            state["goal"] = 0
            return dict(state)

    checks = check_domain(Impure(), states=4)
    relax = next(c for c in checks if c.name == "relax")
    assert not relax.passed and "changed its input (goal)" in relax.detail


def test_the_cli_prints_one_line_per_check_and_exits_1_on_a_failure(capsys):
    assert main(["check-domain", f"{PLUGINS}:Corridor", "--states", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in out[:5]] == [f"PASS {c}" for c in CHECKS]
    assert out[5].startswith("corridor: 5 of 5 checks passed")
    assert main(["check-domain", f"{PLUGINS}:DropsLastAction", "--states", "4"]) == 1
    captured = capsys.readouterr()
    assert captured.out.startswith("FAIL restore: state at ")
    assert "domain" in captured.err and "failed: restore" in captured.err


def test_the_cli_refuses_bad_options_in_one_line(capsys):
    assert main(["check-domain", "lunar-lander", "--options", "[1]"]) == 2
    assert main(["check-domain", "lunar-lander", "--states", "0"]) == 2
    assert main(["check-domain", "lunar-lander", "--options", '{"nope": 1}']) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and all(line.startswith("pifuzz: error: ") for line in err)
