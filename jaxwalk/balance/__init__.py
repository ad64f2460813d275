"""Balance control of THORMANG3 (thesis Ch. 4; ROBOTIS_STACK.md §5), written once for JAX and NumPy.

Two controllers behind one interface, plus an open-loop pass-through::

    state = init_state(params)                     # ControllerState pytree
    state, q_cmd, diag = control_tick(state, ref, meas, params, kind="robotis")   # or "thesis"
    bal_state, corrected_ref, diag = step(state.balance, ref, meas, params, kind)

``ref`` is a :class:`jaxwalk.types.GaitReference` in S_robot, ``meas`` a
:class:`jaxwalk.types.Measurements`, ``params`` a :class:`jaxwalk.params.Params`. Importing this
package does not import JAX.
"""

from jaxwalk.balance.controller import ControllerState, control_tick, hip_yaw_ok, init_state, step  # noqa: F401
from jaxwalk.balance.core import BalanceState, Diagnostics  # noqa: F401
from jaxwalk.balance.phases import LANDING_STATUS_NAMES, ROBOTIS_PHASE_NAMES, THESIS_PHASE_NAMES  # noqa: F401
from jaxwalk.balance.zmp_estimation import estimate_zmp, zmp_dsp, zmp_on_virtual_slope, zmp_ssp  # noqa: F401
