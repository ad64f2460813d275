"""Reality-check suite (jaxwalk.reality): every observation of thesis item 3 is a check with a cited
section and a stated threshold, and the table reports each model's pass/fail. The checks themselves
simulate 30 s of rollouts per model (minutes on CPU): they run in experiments/reality_check.py."""


from jaxwalk import reality
from jaxwalk.cli import main


def test_every_documented_observation_is_a_cited_check_with_a_threshold():
    assert [c.id for c in reality.CHECKS] == list("abcdefghi")
    for c in reality.CHECKS:
        assert c.section and c.observation and c.threshold and callable(c.evaluate)
    res = {"spring": [dict(id=c.id, passed=(c.id == "i"), measured="m") for c in reality.CHECKS],
           "dynamixel": [dict(id=c.id, passed=c.id in "ci", measured="m") for c in reality.CHECKS]}
    t = reality.table(res)
    assert "spring: 1 of 9 checks pass" in t and "dynamixel: 2 of 9 checks pass" in t
    assert t.count("FAIL") == 8 + 7


def test_threshold_logic_on_known_outcomes():
    """A check evaluates the physics it names: (d) passes only when the big-step walk fails."""
    import numpy as np

    from jaxwalk.metrics import FAIL_FALL, FAIL_NONE, Outcome

    def out(ok, code):
        z = np.float32(0.0)
        return Outcome(np.bool_(ok), np.int32(code), np.float32(3.0 if not ok else np.inf), z, z, z, z, z, z, z, z, z,
                       z)

    check_d = {c.id: c for c in reality.CHECKS}["d"]
    assert check_d.evaluate({"big_opc": (out(False, FAIL_FALL), None)})[1] is True
    assert check_d.evaluate({"big_opc": (out(True, FAIL_NONE), None)})[1] is False


def test_cli_refuses_an_unknown_model(capsys):
    assert main(["reality", "--model", "ideal"]) == 2
    assert "unknown model 'ideal'" in capsys.readouterr().err


def test_opc_gains_stand_still_on_the_default_model():
    """Check (b)'s stand half on the default servo and sole (the one reality check under a minute on
    CPU): the ROBOTIS OPC gains stand 10 s without chatter, torque saturation or failure."""
    from jaxwalk import gait, servo, sim

    model, mx = sim._model("johnny5", "rubber")
    out, log = reality._batch([("stand_opc", gait.stand(10.0), reality._gains()["opc"])], "robotis",
                              sim.controller_gait("robotis"), servo.DEFAULT_SERVO, model, mx)
    res = {"stand_opc": (reality._row(out, 0), reality._row(log, 0))}
    fz_std, t_lim, _, ok = reality._still(res, "stand_opc")
    assert ok and fz_std < reality.STILL_FZ_STD and t_lim < reality.STILL_TORQUE_TIME, (fz_std, t_lim, ok)
