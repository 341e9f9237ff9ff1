"""``formulation: task_space``: one or several independent arms, each tip pose an output
(001, eq. 3-6; 000, eq. 11-12); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ...keys import Key
from ..options import TaskSpaceOptions
from ..protocol import Law


class TaskSpace(Law):
    """Independent rigid arms driven by joint torques, each tip pose an output."""
    name = "task_space"
    formulation = "task_space"
    options = TaskSpaceOptions
    joint_friction = True  # its torques are mac.model.rnea's, which carries arms[].friction
    summary = "one or several independent arms, each tip pose an output"
    tables = ("001 Table 1",)
    runtime_parameters = True
    keys = (
        Key("force_integral", "bool", "Integral action on every force output: v = f_d'' - k0 "
            "int(e) - k1 e - k2 e' with the channel polynomial (s^2 + 2 zeta omega_n s + "
            "omega_n^2)(s + omega_n) and the LQ corrector on [int(e), e, e'], summed each tick "
            "over controller.period, in contact and approach alike. Against constant errors of the "
            "model (a wrong arm mass, a sensor bias), which a stiff contact turns into large "
            "force errors; a stiffness error needs none. Needs poles {zeta, omega_n}.",
            default=False, example=True),
    )


LAW = TaskSpace()
