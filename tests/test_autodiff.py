"""Reverse mode through MJX's constraint solve on the shipped physics (issue 21 item 5, jaxwalk.autodiff).

On CI (cheap, MJX steps of the standing robot, contacts on): the solve as a scan of opt.iterations steps
computes what its while_loop computes, and jax.grad through 20 steps agrees, for the knee's response, with
central differences. The same through the closed loop's push-response loss (sim.event_loss) is an experiment
(``experiments/closed_loop_gradients.py``: its reverse-mode compile takes minutes on a 2-core CPU)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from jaxwalk import robot
from jaxwalk.autodiff import reverse_mode_solver

N_STEPS = 20  # 40 ms of physics, both soles on the floor


@pytest.fixture(scope="module")
def stand():
    model = robot.load_model("johnny5", sole="rubber")
    mx = robot.put_model(model, "jax")
    q0, ctrl = robot.initial_state(model)
    d0 = mjx.make_data(mx).replace(qpos=jnp.asarray(q0, jnp.float32), ctrl=jnp.asarray(ctrl, jnp.float32))
    kn = [model.actuator(n).id for n in ("r_leg_kn_p", "l_leg_kn_p")]
    iknee = int(robot.leg_qpos_adr(model)[3])  # r_leg_kn_p

    def steps(d):
        return jax.lax.fori_loop(0, N_STEPS, lambda _, dd: mjx.step(mx, dd), d)

    def shifted(x):
        return d0.replace(ctrl=d0.ctrl.at[jnp.array(kn)].add(x))

    def knee(x):
        """Right knee angle after N_STEPS with both knee targets moved by x rad (the soles' contacts hold the
        robot meanwhile, so the step passes the constraint solve)."""
        return steps(shifted(x)).qpos[iknee]

    # the shipped physics, compiled once: the scan test's reference and the central differences
    return dict(mx=mx, d0=d0, knee=knee, steps=steps, shipped=jax.jit(steps), shifted=shifted, iknee=iknee)


def test_scan_solver_is_the_shipped_physics(stand):
    mx, d0 = stand["mx"], stand["d0"]
    assert int(mx.opt.iterations) == 3
    a = jax.device_get(stand["shipped"](d0))
    with reverse_mode_solver(int(mx.opt.iterations)):
        b = jax.device_get(jax.jit(stand["steps"])(d0))  # a new jit, traced inside: the solve is the scan
    assert float(np.max(np.abs(np.asarray(a._impl.efc_force)))) > 10.0  # the contacts carry the robot
    np.testing.assert_allclose(b.qpos, a.qpos, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.qvel, a.qvel, rtol=0, atol=1e-4)


def test_reverse_mode_through_contacts_matches_central_differences(stand):
    """d(knee angle after 40 ms)/d(knee targets): reverse mode (0.4178; forward mode gave 0.4170, float32
    round-off of the two summation orders, not compiled here to keep CI short) within 5 % of central
    differences (measured: 0.418 against 0.428 at a 1e-3 rad step; 0.433 at 3e-3, 0.553 at 1e-2: the response
    is nonlinear above that). Not everything through the contacts is this good: the pelvis height's float32
    derivative is ~1000x its float64 one (README, "Gradients")."""
    knee, mx = stand["knee"], stand["mx"]
    with pytest.raises(ValueError, match="while_loop"):  # the shipped solve: reverse mode stops here
        jax.grad(knee)(jnp.float32(0.0))

    def knee_rev(x):
        with reverse_mode_solver(int(mx.opt.iterations)):
            return knee(x)

    x = jnp.float32(0.0)
    g_rev = float(jax.jit(jax.grad(knee_rev))(x))
    kj = lambda x: float(stand["shipped"](stand["shifted"](jnp.float32(x))).qpos[stand["iknee"]])  # noqa: E731
    e = 1e-3  # rad
    g_fd = (kj(e) - kj(-e)) / (2 * e)
    print(f"d(knee)/d(knee targets): reverse {g_rev:.6e}, central FD {g_fd:.6e}")
    assert 0.1 < g_rev < 1.0  # the knee moves toward its target, less than all the way in 40 ms
    assert abs(g_rev - g_fd) <= 0.05 * abs(g_fd)
