"""Thesis controller (Sec. 4.2-4.3): Table 4.1 statuses, activation phases, signs, saturation, safety."""

import numpy as np
import pytest

from jaxwalk.balance import LANDING_STATUS_NAMES, THESIS_PHASE_NAMES, control_tick, init_state, step
from jaxwalk.balance.preprocess import body_roll_pitch_quat
from jaxwalk.balance.synthetic import measurement_stream, reference_stream, tick, wrench_to_raw
from jaxwalk.params import default_params

M = 42.533
MG = M * 9.8


def _params(**thesis):
    p = default_params("thesis_start")
    bp = p.balance._replace(**{k: 0.0 for k in p.balance._fields[21:]})  # no filtering: exact timing
    return p._replace(balance=bp, common=p.common._replace(mass=M),
                      ft_calibration=default_params("robotis").ft_calibration,
                      thesis=p.thesis._replace(**thesis))


def _two_steps(t_land_r, t_land_l, lift_r=0.15, lift_l=1.15, duration=2.3):
    """Table 4.1 gait: two 1 s steps from t = 0 (right, then left); touch-down times given."""
    ref = reference_stream(duration, n_steps=2, t_stand=0.0)
    meas = measurement_stream(ref, noise_f=0.0, noise_t=0.0, imu_noise=0.0, roll_amp=0.0, pitch_amp=0.0)
    ft_r, ft_l = [], []
    for k, t in enumerate(ref.t):
        air_r, air_l = lift_r <= t < t_land_r, lift_l <= t < t_land_l
        wr = 0.0 if air_r else (1.0 if air_l else 0.5)
        r = tick(ref, k)
        ft_r.append(wrench_to_raw(np.array([0, 0, -wr * MG, 0, 0, 0.0]), r.rf_rpy))
        ft_l.append(wrench_to_raw(np.array([0, 0, -(1 - wr) * MG, 0, 0, 0.0]), r.lf_rpy))
    return ref, meas._replace(ft_r=np.array(ft_r), ft_l=np.array(ft_l))


def _run(ref, meas, p, kind="thesis"):
    st = init_state(p, tick(ref, 0), tick(meas, 0)).balance
    rows = []
    for k in range(len(ref.t)):
        st, out, d = step(st, tick(ref, k), tick(meas, k), p, kind)
        rows.append(d)
    return rows


def _changes(ts, values):
    out = [(ts[0], values[0])]
    for t, v in zip(ts[1:], values[1:]):
        if v != out[-1][1]:
            out.append((t, v))
    return out


@pytest.fixture(scope="module")
def table41():
    ref, meas = _two_steps(t_land_r=0.85, t_land_l=1.95)  # early right landing, late left landing
    p = _params(dsp_fz_p=2e-5, impact_d=4000.0, impact_k=40000.0)
    p = p._replace(balance=p.balance._replace(**{k: 0.0 for k in p.balance._fields[3:21]}))  # isolate z loops
    return ref, _run(ref, meas, p)


def test_table_4_1_phases_and_statuses(table41):
    ref, rows = table41
    t = np.round(ref.t, 3)
    names = [THESIS_PHASE_NAMES[int(d.phase)] for d in rows]
    order = [n for _, n in _changes(t, names)]
    assert order == ["DSP_MID_TO_L", "RAISING_R", "SWINGING_R_1", "SWINGING_R_2", "LANDING_R", "DSP_L_TO_MID",
                     "DSP_MID_TO_R", "RAISING_L", "SWINGING_L_1", "SWINGING_L_2", "LANDING_L", "DSP_R_TO_MID",
                     "STANDING"]
    st_r = _changes(t, [LANDING_STATUS_NAMES[int(d.landing_status[0])] for d in rows])
    st_l = _changes(t, [LANDING_STATUS_NAMES[int(d.landing_status[1])] for d in rows])
    # early landing of the right foot at 0.85 s < ssp_end 0.9 s; reset when the left foot starts its SSP
    assert [s for _, s in st_r] == ["NO_LANDING", "EARLY_LANDING", "NO_LANDING"]
    assert st_r[1][0] == 0.856 and 1.1 < st_r[2][0] <= 1.11
    # late landing of the left foot: HAS_NOT_LANDED after ssp_end 1.9 s, LATE_LANDING at 1.95 s
    assert [s for _, s in st_l] == ["NO_LANDING", "HAS_NOT_LANDED", "LATE_LANDING", "NO_LANDING"]
    assert 1.9 < st_l[1][0] <= 1.91 and st_l[2][0] == 1.952
    det_r = _changes(t, [bool(d.landing_detect[0]) for d in rows])
    det_l = _changes(t, [bool(d.landing_detect[1]) for d in rows])
    assert [v for _, v in det_r] == [True, False, True] and [v for _, v in det_l] == [True, False, True]
    first = _changes(t, [bool(d.first_step) for d in rows])
    last = _changes(t, [bool(d.last_step) for d in rows])
    assert [v for _, v in first] == [True, False] and first[1][0] == 0.856
    assert [v for _, v in last] == [False, True, False] and last[1][0] == 1.0 and last[2][0] == 2.0


def test_dsp_pd_activation_and_signs(table41):
    ref, rows = table41
    t = np.round(ref.t, 3)
    act = _changes(t, [bool(d.dsp_active) for d in rows])
    # on at the early landing, off when the left foot lifts (after both detectors were true),
    # on again on entering DSP_R_TO_MID (before the late landing), then kept while standing
    assert act == [(0.0, False), (0.856, True), (1.152, False), (1.904, True)]
    k_early = int(np.argmin(np.abs(t - 0.88)))  # right foot landed early: the landing offset keeps it up
    assert rows[k_early].rf_adj[2] > 1e-4
    k_late = int(np.argmin(np.abs(t - 1.93)))  # left foot late: the DSP PD pushes it down, right up
    assert rows[k_late].lf_adj[2] < 0 < rows[k_late].rf_adj[2]
    # continuity: switching a controller off hands its output to the quintic return without a jump
    # (the synthetic loads step by m g / 2 in one tick, so only the switch-off instants are checked)
    z = np.array([[d.rf_adj[2], d.lf_adj[2]] for d in rows])
    k_off = int(np.argmin(np.abs(t - 1.152)))
    assert np.abs(z[k_off] - z[k_off - 1]).max() < 1e-4
    k_reset = int(np.argmin(np.abs(t - 1.104)))  # right landing block off (left starts its SSP)
    assert np.abs(z[k_reset] - z[k_reset - 1]).max() < 1e-4
    # the vertical corrections are back to ~0 at the end of the next SSP (quintic return)
    k = int(np.argmin(np.abs(t - 1.85)))
    assert abs(rows[k].rf_adj[2]) < 1e-6


def test_imu_correction_sign_and_coplanarity():
    ref = tick(reference_stream(0.1), 0)
    base = tick(measurement_stream(reference_stream(0.1), noise_f=0, noise_t=0, imu_noise=0, roll_amp=0, pitch_amp=0), 0)
    p = _params()
    p = p._replace(balance=p.balance._replace(foot_roll_torque_p_gain=0.0, foot_pitch_torque_p_gain=0.0,
                                              foot_roll_torque_d_gain=0.0, foot_pitch_torque_d_gain=0.0))
    st = init_state(p).balance
    _, out, d = step(st, ref, base._replace(imu_quat=body_roll_pitch_quat(0.04, 0.0)), p, "thesis")
    assert d.rf_adj[3] > 0 and d.rf_adj[2] < 0 < d.lf_adj[2]
    # eq. 4.12-4.13: the feet stay coplanar: their relative position is rotated by R_adj exactly
    from jaxwalk.kinematics import rpy_to_matrix
    r_adj = rpy_to_matrix(np.array([d.rf_adj[3], d.rf_adj[4], 0.0]))
    rel = out.rf_pos - out.lf_pos
    np.testing.assert_allclose(rel, r_adj @ (ref.rf_pos - ref.lf_pos), atol=1e-12)


def test_saturation_new_limits():
    ref = tick(reference_stream(0.1), 0)
    base = tick(measurement_stream(reference_stream(0.1), noise_f=0, noise_t=0, imu_noise=0, roll_amp=0, pitch_amp=0), 0)
    p = _params()
    st = init_state(p).balance
    _, _, d = step(st, ref, base._replace(imu_quat=body_roll_pitch_quat(0.2, -0.2)), p, "thesis")
    assert d.saturated
    np.testing.assert_allclose(np.abs(d.rf_adj[3:5]), 0.13, rtol=1e-12)  # Table E.9
    assert np.all(np.abs(d.rf_adj[0:2]) <= 0.01 + 1e-15) and abs(d.rf_adj[2]) <= 0.03 + 1e-15


@pytest.mark.parametrize("fault", ["tilt", "frozen_ft"])
def test_safety_stop_holds_command(fault):
    ref_s = reference_stream(1.0)
    meas_s = measurement_stream(ref_s, seed=2)
    p = _params()
    k_fault = 40
    if fault == "tilt":
        q = meas_s.imu_quat.copy()
        q[k_fault:] = body_roll_pitch_quat(0.3, 0.0)  # beyond 0.23 rad
        meas_s = meas_s._replace(imu_quat=q)
    else:
        ft = meas_s.ft_r.copy()
        ft[k_fault:] = ft[k_fault]  # right F/T frozen
        meas_s = meas_s._replace(ft_r=ft)
    st = init_state(p, tick(ref_s, 0), tick(meas_s, 0))
    qs, stops = [], []
    for k in range(len(ref_s.t)):
        st, q, d = control_tick(st, tick(ref_s, k), tick(meas_s, k), p, "thesis")
        qs.append(q)
        stops.append(bool(d.stopped))
    k_stop = stops.index(True)
    if fault == "tilt":
        assert k_stop == k_fault
    else:  # frozen for freeze_time = 0.2 s = 25 ticks
        assert k_stop == k_fault + 25
    assert all(stops[k_stop:])
    qs = np.array(qs)
    assert np.all(qs[k_stop:] == qs[k_stop - 1])
    assert np.abs(np.diff(qs[:k_stop], axis=0)).max() > 0
    # the ROBOTIS preset has no safety features: the same fault does not stop it
    pr = default_params("robotis")
    st = init_state(pr, tick(ref_s, 0), tick(meas_s, 0))
    for k in range(len(ref_s.t)):
        st, q, d = control_tick(st, tick(ref_s, k), tick(meas_s, k), pr, "robotis")
        assert not d.stopped


@pytest.mark.parametrize("kind", ["thesis", "robotis"])
def test_fall_detection_measures_the_tilt_against_the_commanded_lean(kind):
    """Sec. 4.3.2's |pitch| > 0.23 rad, taken against the commanded CoB pitch: a planned 0.3 rad lean
    (the GPG's stair options) that the body follows is no fall; 0.3 rad beyond it is, at once."""
    ref_s = reference_stream(1.0)
    rpy = ref_s.cob_rpy.copy()
    rpy[:, 1] = 0.3
    ref_s = ref_s._replace(cob_rpy=rpy)
    p = _params() if kind == "thesis" else default_params("robotis")
    p = p._replace(safety=p.safety._replace(fall_enable=1.0, comm_enable=0.0))
    # the ROBOTIS IMU low-pass (40 Hz, alpha 0.668 per 8 ms tick) passes 0.23 of the 0.3 rad step at its
    # second tick (0.668 x 0.3 = 0.20, 0.890 x 0.3 = 0.27 rad)
    late = 1 if kind == "robotis" else 0
    for tilt, k_fault, want in ((0.3, 0, None), (0.6, 40, 40 + late)):
        meas_s = measurement_stream(ref_s, seed=2)
        q = meas_s.imu_quat.copy()
        q[:] = body_roll_pitch_quat(0.0, 0.3)
        q[k_fault:] = body_roll_pitch_quat(0.0, tilt)
        meas_s = meas_s._replace(imu_quat=q)
        st = init_state(p, tick(ref_s, 0), tick(meas_s, 0))
        stops = []
        for k in range(len(ref_s.t)):
            st, _, d = control_tick(st, tick(ref_s, k), tick(meas_s, k), p, kind)
            stops.append(bool(d.stopped))
        assert (stops.index(True) if any(stops) else None) == want, (kind, tilt)


def test_open_loop_passthrough():
    ref_s = reference_stream(0.2)
    meas_s = measurement_stream(ref_s)
    p = default_params("zero")
    st = init_state(p)
    from jaxwalk.kinematics import legs_ik
    for k in range(len(ref_s.t)):
        r = tick(ref_s, k)
        st, q, d = control_tick(st, r, tick(meas_s, k), p, "open_loop")
        q_ik, _ = legs_ik(r.rf_pos, r.rf_rpy, r.lf_pos, r.lf_rpy, r.cob_pos, r.cob_rpy)
        np.testing.assert_allclose(q, q_ik, atol=1e-12)
    with pytest.raises(ValueError, match="unknown controller kind"):
        control_tick(st, r, tick(meas_s, 0), p, "pid")


def test_early_landing_is_loaded_towards_the_weight():
    """Sec. 4.2.3: at the impact the landed foot's desired Fz is the measured one, then a quarter sine
    brings it to -m g (the foot will carry the robot): the impact reducer pushes the foot down
    (loads it), never lifts it. The old blend back to the nominal ROBOTIS trajectory (~0 N for a foot
    that lands before ssp_end) lifted it by ~7 mm."""
    ref, meas = _two_steps(t_land_r=0.85, t_land_l=1.95)
    p = _params(dsp_fz_p=0.0, landing_offset_enable=0.0)  # isolate the impact reducer (eq. 4.18)
    p = p._replace(balance=p.balance._replace(**{k: 0.0 for k in p.balance._fields[3:21]}))
    rows = _run(ref, meas, p)
    t = np.round(ref.t, 3)
    k_imp = int(np.flatnonzero(t == 0.856)[0])  # detection of the early right landing (first test above)
    ramp = float(p.thesis.impact_ramp_time)
    k_end = int(np.flatnonzero(t >= t[k_imp] + ramp - 1e-9)[0])  # first tick with the ramp complete
    k_reset = int(np.flatnonzero(t >= 1.104)[0])  # left foot starts its SSP: the status resets
    fz_des = np.array([float(d.f_des[0][2]) for d in rows])
    fz_meas = np.array([float(d.ft[0][2]) for d in rows])
    assert fz_des[k_imp] == pytest.approx(fz_meas[k_imp], abs=1e-6)  # reset to the measured force
    seg = fz_des[k_imp:k_end + 1]
    assert np.all(np.diff(seg) <= 1e-9)  # monotone towards the weight
    # quarter sine: F_imp + (-m g - F_imp) sin(pi/2 tau)
    tau = np.clip((t[k_imp:k_end + 1] - t[k_imp]) / ramp, 0, 1)
    np.testing.assert_allclose(seg, fz_meas[k_imp] + (-MG - fz_meas[k_imp]) * np.sin(0.5 * np.pi * tau), atol=1e-6)
    np.testing.assert_allclose(fz_des[k_end:k_reset], -MG, atol=1e-6)
    dz = np.array([float(d.rf_adj[2]) for d in rows[k_imp:k_reset]])
    assert dz.max() <= 1e-9 and dz.min() < -1e-3  # loaded (foot pushed down), never lifted


def test_last_landing_is_brought_to_the_standing_share():
    """The walk's last landing: the foot will share the weight, so the target is -m g / 2 (the ROBOTIS
    phase 4/8 target before STANDING); the reset in STANDING is then continuous."""
    ref, meas = _two_steps(t_land_r=0.85, t_land_l=1.95)
    p = _params(dsp_fz_p=0.0, landing_offset_enable=0.0)
    p = p._replace(balance=p.balance._replace(**{k: 0.0 for k in p.balance._fields[3:21]}))
    rows = _run(ref, meas, p)
    t = np.round(ref.t, 3)
    fz_l = np.array([float(d.f_des[1][2]) for d in rows])
    k_late = int(np.flatnonzero(t == 1.952)[0])
    k_end = int(np.flatnonzero(t >= t[k_late] + float(p.thesis.impact_ramp_time) - 1e-9)[0])
    np.testing.assert_allclose(fz_l[k_end:], -0.5 * MG, atol=1e-6)
