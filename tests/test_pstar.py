"""p* = α(1 − Δ) against values computed by hand, under both normalisations of the returns."""

import math

import pytest

from pifuzz_rllib.core.pstar import delta, normalised, p_star, scale


def test_positive_returns_follow_the_paper_exactly():
    # M = max r = 10: r̂ = 0.5, 1.0, 0.8; |Δr̂| = 0.5, 0.2; Δ = 0.35; p* = 0.5 * 0.65
    assert normalised([5.0, 10.0, 8.0]).tolist() == [0.5, 1.0, 0.8]
    assert delta([5.0, 10.0, 8.0]) == pytest.approx(0.35)
    assert p_star([5.0, 10.0, 8.0], alpha=0.5) == pytest.approx(0.325)


def test_goto_object_alpha():
    # r̂ = 1, 0.5, 1, 0.5: Δ = 0.5; p* = 0.35 * 0.5
    assert p_star([1.0, 0.5, 1.0, 0.5], alpha=0.35) == pytest.approx(0.175)


def test_constant_returns_give_alpha():
    assert p_star([3.0] * 7, alpha=0.5) == 0.5
    assert p_star([-3.0] * 7, alpha=0.5) == 0.5


def test_the_paper_divides_negative_returns_by_their_maximum():
    # M = max r = -50: r̂ = 2, 4, 1; |Δr̂| = 2, 3; Δ = 2.5: p* = 0.5 * (1 - 2.5) < 0, clipped to 0
    assert scale([-100.0, -200.0, -50.0]) == -50.0
    assert normalised([-100.0, -200.0, -50.0]).tolist() == [2.0, 4.0, 1.0]
    assert delta([-100.0, -200.0, -50.0]) == pytest.approx(2.5)
    assert p_star([-100.0, -200.0, -50.0], alpha=0.5) == 0.0


def test_the_paper_on_steady_negative_returns():
    # M = -100: r̂ = 1.1, 1.0, 1.05; |Δr̂| = 0.1, 0.05; Δ = 0.075; p* = 0.5 * 0.925
    assert p_star([-110.0, -100.0, -105.0], alpha=0.5) == pytest.approx(0.4625)


def test_max_abs_divides_negative_returns_by_the_largest_magnitude():
    # max |r| = 200: r̂ = -0.5, -1.0, -0.25; |Δr̂| = 0.5, 0.75; Δ = 0.625; p* = 0.5 * 0.375
    assert normalised([-100.0, -200.0, -50.0], "max_abs").tolist() == [-0.5, -1.0, -0.25]
    assert p_star([-100.0, -200.0, -50.0], alpha=0.5, normalisation="max_abs") == pytest.approx(0.1875)


def test_mixed_signs_where_the_maximum_is_not_the_largest_magnitude():
    # paper: M = 50: r̂ = -3, 1, 0; |Δr̂| = 4, 1; Δ = 2.5: clipped to 0
    assert delta([-150.0, 50.0, 0.0]) == pytest.approx(2.5)
    assert p_star([-150.0, 50.0, 0.0], alpha=0.5) == 0.0
    # max_abs: M = 150: r̂ = -1, 1/3, 0; |Δr̂| = 4/3, 1/3; Δ = 5/6; p* = 0.5/6
    assert p_star([-150.0, 50.0, 0.0], alpha=0.5, normalisation="max_abs") == pytest.approx(0.5 / 6)


def test_both_normalisations_agree_when_the_largest_return_is_the_largest_magnitude():
    r = [2.0, -1.0, 4.0, 3.5]
    assert p_star(r, 0.5, "paper") == p_star(r, 0.5, "max_abs") == pytest.approx(0.5 * (1 - (0.75 + 1.25 + 0.125) / 3))


def test_a_sign_flip_of_the_largest_return_clips_to_zero():
    # r̂ = 1, -1, 1: Δ = 2, α(1 − Δ) < 0, clipped to 0
    assert p_star([10.0, -10.0, 10.0], alpha=0.5) == 0.0


def test_a_zero_maximum_is_the_limit_of_the_formula():
    # M = 0 is undefined: equal returns are perfectly stable (Δ = 0), unequal ones give Δ = ∞ (p* = 0)
    assert delta([0.0, 0.0, 0.0]) == 0.0
    assert p_star([0.0, 0.0], alpha=0.5) == 0.5
    assert delta([0.0, -1.0, 0.0]) == math.inf
    assert p_star([-1.0, 0.0, -1.0], alpha=0.5) == 0.0
    with pytest.raises(ZeroDivisionError):
        normalised([0.0, -1.0])
    assert p_star([0.0, 0.0], alpha=0.5, normalisation="max_abs") == 0.5


@pytest.mark.parametrize("normalisation", ["paper", "max_abs"])
def test_scale_invariance(normalisation):
    r = [-3.0, 7.0, 2.5, 6.0]
    assert p_star(r, 0.5, normalisation) == pytest.approx(p_star([x * 1000 for x in r], 0.5, normalisation))


def test_fewer_than_two_returns_give_zero():
    assert p_star([], 0.5) == 0.0
    assert p_star([4.0], 0.5) == 0.0
    with pytest.raises(ValueError):
        delta([4.0])


@pytest.mark.parametrize("alpha", [-0.1, 1.5, math.nan])
def test_alpha_outside_the_unit_interval_is_refused(alpha):
    with pytest.raises(ValueError):
        p_star([1.0, 2.0], alpha)


def test_an_unknown_normalisation_is_refused():
    with pytest.raises(ValueError, match="normalisation"):
        p_star([1.0, 2.0], 0.5, "mean")
