"""The gradient mode's loss (issue 21 item 5, jaxwalk.sim.event_loss): its horizon covers the pushes it is
named for, and it is free of constant offsets. Cheap: the windows from push records and the loss's reduction
(``event_response``) on synthetic trajectories; no closed loop is compiled (its derivative against central
differences is ``experiments/closed_loop_gradients.py``, README "Gradients through the closed loop")."""

import numpy as np
import pytest

from jaxwalk import randomize as RZ
from jaxwalk import scenarios as SC
from jaxwalk import sim


def _pushes(*records):
    t, dur, force, h = (np.stack(x) for x in zip(*records))
    return RZ.Pushes(t=t, duration=dur, force=force, height=h)


def test_windows_cover_every_push_and_its_recovery():
    stand_push = SC.get("stand_push").pushes  # the scenario's two pushes: 40 N at 2 s and 5 s, 0.2 s each
    quiet = SC.push_record((), RZ.MAX_PUSHES)
    P = _pushes(SC.push_record(stand_push, RZ.MAX_PUSHES), quiet)
    plan_ticks = 1001
    a, t1, b, n = sim.event_windows(P, plan_ticks)
    last_end = max(t0 + d for t0, d, _ in stand_push)
    assert t1[0] == pytest.approx(min(t0 for t0, _, _ in stand_push))  # the loss starts at the first push
    assert a[0] == pytest.approx(t1[0] - sim.EVENT_PRE_S)  # its baseline just before it
    assert b[0] == pytest.approx(last_end + sim.EVENT_RECOVERY_S)  # and ends 1 s after the last push
    assert n * sim.DT >= b[0] and (n - 1) * sim.DT < b[0]  # the horizon reaches the last window's end
    # the rollout without a push: the settling after the baseline [0, 0.2 s)
    assert (a[1], t1[1], b[1]) == pytest.approx((0.0, sim.EVENT_PRE_S, sim.EVENT_PRE_S + sim.EVENT_RECOVERY_S))
    # a plan shorter than the windows caps the horizon
    assert sim.event_windows(P, 300)[3] == 300


def test_response_is_free_of_constant_offsets_and_counts_only_the_window():
    T, dt = 200, sim.DT
    tk = np.arange(T) * dt
    a, t1, b = np.array([0.2]), np.array([0.4]), np.array([1.2])
    bump = np.where((tk >= 0.4) & (tk < 0.6), 0.01, 0.0)  # a 1 cm CoB excursion after the event
    e = np.zeros((1, T, 3))
    e[0, :, 0] = bump
    th = np.zeros((1, T, 2))
    th[0, :, 1] = 0.5 * bump  # and a pitch of 5 mrad
    base = np.asarray(sim.event_response(e, th, a, t1, b))
    win = (tk >= 0.4) & (tk < 1.2)
    want = np.sum(bump[win] ** 2 * 1.25) / np.sum(win)  # |e|^2 + |th|^2, mean over the window
    np.testing.assert_allclose(base, [want], rtol=1e-6)
    # a constant offset (standing tracking error, a tilted stance) changes nothing
    off = np.asarray(sim.event_response(e + np.array([0.02, -0.01, 0.005]), th + np.array([0.03, -0.02]), a, t1, b))
    np.testing.assert_allclose(off, base, rtol=1e-5)
    # what happens before the baseline or after the window is not counted
    e2 = e.copy()
    e2[0, tk < 0.2, 1] = 0.1
    e2[0, tk >= 1.2, 2] = 0.1
    np.testing.assert_allclose(np.asarray(sim.event_response(e2, th, a, t1, b)), base, rtol=1e-6)
    # the response grows with the excursion (the loss ranks a larger push response worse)
    assert np.asarray(sim.event_response(2 * e, 2 * th, a, t1, b))[0] == pytest.approx(4 * base[0], rel=1e-5)
