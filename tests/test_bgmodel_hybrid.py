"""Hybrid systems and Filippov sliding (``bgmodel.hybrid``) against closed forms derived by hand:
a bouncing ball (impact times, the Zeno time), a ballistic flight with a known landing, a relay
that chatters without a sliding mode and slides with one, stick-slip on a belt."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bgmodel import (
    Guard,
    Mode,
    ModeChangeLimitError,
    SlidingModeError,
    filippov_sliding,
    simulate_hybrid,
    to_mode,
)

G = 10.0  # m/s^2, round numbers for the closed forms
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def _dropped_ball(e: float) -> dict[str, Mode]:
    """(h m, v m/s) falling under G; at h = 0 going down the speed is reversed and scaled by e."""

    def bounce(t: float, y: np.ndarray) -> tuple[str, np.ndarray]:
        return "fall", np.array([0.0, -e * y[1]])

    floor = Guard(lambda t, y: y[0], -1.0, bounce)
    return {"fall": Mode(lambda t, y: [y[1], -G], [floor])}


def test_bouncing_ball_impact_times() -> None:
    # Dropped from h0 = 1.25 m: t1 = sqrt(2 h0 / G) = 0.5 s, hitting at G t1 = 5 m/s. Each
    # bounce leaves at e times the impact speed and, ballistic, returns at that speed after
    # 2 e v / G = 2 e x (the previous flight's half), so t_k = t1 (1 + 2 (e + ... + e^(k-1))).
    # With e = 1/2: t_k = 0.5 (3 - 2^(2 - k)) = 0.5, 1.0, 1.25, 1.375, ... -> 1.5 s.
    # Before 1.49 s: 1.5 - t_k = 2^(1 - k) > 0.01 for k <= 7.
    run = simulate_hybrid(_dropped_ball(0.5), "fall", [1.25, 0.0], (0.0, 1.49), [0.0, 1.49],
                          **TIGHT)  # fmt: skip
    expected = [0.5 * (3 - 2.0 ** (2 - k)) for k in range(1, 8)]
    assert run.mode_changes == 7
    assert [t for t, _, _ in run.transitions] == pytest.approx(expected, rel=1e-9)
    assert all(left == entered == "fall" for _, left, entered in run.transitions)


def test_zeno_accumulation_stops_at_the_mode_change_limit() -> None:
    # The impacts accumulate at t_inf = t1 (1 + e) / (1 - e) = 0.5 * 1.5 / 0.5 = 1.5 s; a run
    # past it stops at the 31st change with a limit of 30, at t_31 = 1.5 - 2^-30 s.
    with pytest.raises(ModeChangeLimitError) as caught:
        simulate_hybrid(_dropped_ball(0.5), "fall", [1.25, 0.0], (0.0, 2.0), [0.0, 2.0],
                        max_mode_changes=30, **TIGHT)  # fmt: skip
    assert caught.value.limit == 30
    assert caught.value.time_s == pytest.approx(1.5 - 2.0**-30, abs=1e-12)


def _launched_ball(e: float, rest_below_m_s: float) -> dict[str, Mode]:
    """A ball thrown up from the floor: its flight's landing known at its entry (2 v / G); it
    bounces back at e times the speed, or comes to rest if that is below ``rest_below_m_s``."""

    def landing(t: float, y: np.ndarray) -> tuple[float, object]:
        speed = float(y[1])

        def land(t_land: float, y_land: np.ndarray) -> tuple[str, np.ndarray]:
            if e * speed < rest_below_m_s:
                return "rest", np.zeros(2)
            return "flight", np.array([0.0, e * speed])

        return t + 2.0 * speed / G, land

    return {
        "flight": Mode(lambda t, y: [y[1], -G], end=landing),  # type: ignore[arg-type]
        "rest": Mode(lambda t, y: [0.0, 0.0]),
    }


def test_known_landing_times_and_the_choice_of_rest() -> None:
    # v0 = 4 m/s, e = 1/2: flights of 2 v / G = 0.8, 0.4, 0.2, 0.1 s at 4, 2, 1, 0.5 m/s, so
    # landings at 0.8, 1.2, 1.4, 1.5 s; the fourth would leave at 0.25 < 0.3 m/s: rest from
    # 1.5 s. Inside flight k (from t_k at v_k): h = v_k (t - t_k) - G (t - t_k)^2 / 2.
    times = np.arange(20) * 0.1 + 0.05
    run = simulate_hybrid(_launched_ball(0.5, 0.3), "flight", [0.0, 4.0], (0.0, 2.0), times,
                          **TIGHT)  # fmt: skip
    starts, speeds = [0.0, 0.8, 1.2, 1.4], [4.0, 2.0, 1.0, 0.5]
    assert [(round(t, 12), entered) for t, _, entered in run.transitions] == [
        (0.8, "flight"), (1.2, "flight"), (1.4, "flight"), (1.5, "rest")
    ]  # fmt: skip
    for t, h, mode in zip(times, run.y[0], run.modes, strict=True):
        if t > 1.5:
            assert (mode, h) == ("rest", 0.0)
            continue
        k = sum(t > s for s in starts) - 1
        tau = t - starts[k]
        assert mode == "flight"
        assert h == pytest.approx(speeds[k] * tau - G * tau**2 / 2, abs=1e-12)


def test_reset_map_is_applied_exactly() -> None:
    # Frozen states (y' = 0, which every Runge-Kutta step keeps bit for bit) until the known
    # end at 1 s, then y -> (3 y0 + 1, -y1): the samples from 1 s on (a sample at the
    # transition's time belongs to the mode entered there) are the map's values exactly.
    def reset(y: np.ndarray) -> np.ndarray:
        return np.array([3.0 * y[0] + 1.0, -y[1]])

    modes = {
        "before": Mode(lambda t, y: [0.0, 0.0], end=lambda t, y: (1.0, to_mode("after", reset))),
        "after": Mode(lambda t, y: [0.0, 0.0]),
    }
    run = simulate_hybrid(modes, "before", [0.1, 0.7], (0.0, 2.0), [0.5, 1.0, 2.0])
    assert run.modes == ("before", "after", "after")
    assert run.y[:, 0].tolist() == [0.1, 0.7]
    assert run.y[:, 1].tolist() == run.y[:, 2].tolist() == [3.0 * 0.1 + 1.0, -0.7]


def _relay(c: float, start_guard_s: float) -> dict[str, Mode]:
    """x' = -sign(x) + c as two modes, each left where x crosses 0 (set there to exactly 0)."""
    back = {"above": "below", "below": "above"}

    def cross(mode: str) -> Guard:
        jump = to_mode(back[mode], lambda y: np.zeros(1))
        return Guard(lambda t, y: y[0], -1.0 if mode == "above" else 1.0, jump, start_guard_s)

    return {
        "above": Mode(lambda t, y: [c - 1.0], [cross("above")]),
        "below": Mode(lambda t, y: [c + 1.0], [cross("below")]),
    }


def test_relay_without_a_sliding_mode_chatters_into_the_limit() -> None:
    # From x0 = 1 at x' = c - 1 = -0.5 the relay reaches 0 at t* = 2 s. Each mode then leaves
    # x = 0 towards its own guard: without a start guard every crossing is found at once, all
    # 21 changes at t* (no time passes); with a start guard of 1 ms each mode lasts exactly
    # that, so change k is at t* + (k - 1) ms and the 21st at 2.02 s.
    for guard_s, at in ((0.0, 2.0), (1e-3, 2.02)):
        with pytest.raises(ModeChangeLimitError) as caught:
            simulate_hybrid(_relay(0.5, guard_s), "above", [1.0], (0.0, 3.0), [0.0, 3.0],
                            max_mode_changes=20)  # fmt: skip
        assert caught.value.time_s == pytest.approx(at, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(c=st.floats(-0.9, 0.9), x0=st.floats(0.1, 2.0))
def test_relay_enters_a_sliding_mode_and_stays(c: float, x0: float) -> None:
    # x' = -sign(x) + c, |c| < 1: from x0 > 0 at x' = c - 1 it reaches 0 at t* = x0 / (1 - c).
    # On x = 0 (normal +1 from the side x < 0, f_on = 1 + c, into x > 0, f_off = c - 1) both
    # fields point at the surface; lam = -(c - 1) / ((1 + c) - (c - 1)) = (1 - c) / 2, and the
    # sliding field lam (1 + c) + (1 - lam)(c - 1) = 0: x stays at 0.
    def slide(t: float, y: np.ndarray) -> np.ndarray:
        return filippov_sliding([1.0 + c], [c - 1.0], 1.0 + c, c - 1.0)[0]

    modes = {
        "above": Mode(lambda t, y: [c - 1.0],
                      [Guard(lambda t, y: y[0], -1.0, to_mode("sliding", lambda y: 0.0 * y))]),
        "sliding": Mode(slide),
    }  # fmt: skip
    arrival = x0 / (1.0 - c)
    times = np.linspace(0.0, 2.0 * arrival, 20)  # none at the arrival (k / 19 = 1/2)
    run = simulate_hybrid(modes, "above", [x0], (0.0, times[-1]), times)
    assert run.mode_changes == 1
    assert run.transitions[0][0] == pytest.approx(arrival, rel=1e-9)
    before = times < arrival
    assert np.allclose(run.y[0, before], x0 - (1.0 - c) * times[before], rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(run.y[0, times > arrival]) <= 1e-12)
    assert all(m == ("above" if b else "sliding") for m, b in zip(run.modes, before, strict=True))
    assert filippov_sliding([1.0 + c], [c - 1.0], 1.0 + c, c - 1.0)[1] == pytest.approx(
        (1.0 - c) / 2.0, rel=1e-12
    )


def test_filippov_refuses_a_surface_that_does_not_attract() -> None:
    with pytest.raises(SlidingModeError, match="does not attract"):  # both cross it upwards
        filippov_sliding([1.0, 2.0], [3.0, 1.0], 2.0, 1.0)
    with pytest.raises(SlidingModeError, match="does not attract"):  # both leave it
        filippov_sliding([1.0, -2.0], [3.0, 1.0], -2.0, 1.0)
    with pytest.raises(SlidingModeError, match="tangent"):
        filippov_sliding([1.0, 0.0], [3.0, 0.0], 0.0, 0.0)
    # Past its exit the combination continues: n.f_on = -1, n.f_off = -3 give
    # lam = 3 / (-1 + 3) = 1.5, and 1.5 (2, 0) - 0.5 (0, 4) = (3, -2).
    field, share = filippov_sliding([2.0, 0.0], [0.0, 4.0], -1.0, -3.0, beyond_exit=True)
    assert share == 1.5
    assert field.tolist() == [3.0, -2.0]


def test_stick_slip_on_a_belt() -> None:
    # A block (m = 1 kg) on a belt at v_b = 1 m/s, held by a spring k = 1 N/m; static friction
    # F_s = 1 N, kinetic F_k = 0.5 N. It sticks (x' = v_b) from x = 0 until k x = F_s: slip at
    # t = 1 s, x_s = 1 m. Slipping back (v < v_b, friction +F_k): x'' = -(x - x_k), x_k = 0.5 m,
    # so x = x_k + A cos(tau) + v_b sin(tau), A = 0.5 m, v = v_b again at
    # tau* = 2 pi - 2 atan(A / v_b), where x = 2 x_k - x_s = 0 (energy about x_k): it sticks
    # again (|k x| <= F_s), for (x_s - 0) / v_b = 1 s. Transitions at 1, 1 + tau*, 2 + tau*.
    def stick(t: float, y: np.ndarray) -> tuple[str, np.ndarray]:
        return "stick", np.array([y[0], 1.0])

    modes = {
        "stick": Mode(lambda t, y: [1.0, 0.0],
                      [Guard(lambda t, y: y[0] - 1.0, 1.0, to_mode("slip"))]),
        "slip": Mode(lambda t, y: [y[1], 0.5 - y[0]],
                     [Guard(lambda t, y: y[1] - 1.0, 1.0, stick, start_guard_s=1e-9)]),
    }  # fmt: skip
    tau = 2.0 * math.pi - 2.0 * math.atan(0.5)
    times = np.array([3.0, 1.5 + tau, 12.0])
    run = simulate_hybrid(modes, "stick", [0.0, 1.0], (0.0, 12.0), times, **TIGHT)
    assert [entered for _, _, entered in run.transitions] == ["slip", "stick", "slip"]
    assert [t for t, _, _ in run.transitions] == pytest.approx([1.0, 1.0 + tau, 2.0 + tau],
                                                               rel=1e-8)  # fmt: skip
    assert run.y[0, 0] == pytest.approx(0.5 + 0.5 * math.cos(2.0) + math.sin(2.0), abs=1e-8)
    assert run.modes[1] == "stick" and run.y[1, 1] == 1.0  # the reset's v_b, kept exactly
    assert run.y[0, 1] == pytest.approx(0.5, abs=1e-8)  # half-way through the stick
    # 12 s is tau' = 12 - 2 - tau into the second slip (from x_s again at v_b)
    assert run.y[0, 2] == pytest.approx(0.5 + 0.5 * math.cos(10 - tau) + math.sin(10 - tau),
                                        abs=1e-7)  # fmt: skip


def test_guards_and_modes_are_checked() -> None:
    with pytest.raises(ValueError, match="direction"):
        Guard(lambda t, y: y[0], 0.0, to_mode("a"), start_guard_s=1e-9)
    with pytest.raises(ValueError, match="unknown mode"):
        simulate_hybrid({"a": Mode(lambda t, y: [1.0])}, "b", [0.0], (0.0, 1.0), [1.0])
    with pytest.raises(ValueError, match="t_eval"):
        simulate_hybrid({"a": Mode(lambda t, y: [1.0])}, "a", [0.0], (0.0, 1.0), [2.0])
