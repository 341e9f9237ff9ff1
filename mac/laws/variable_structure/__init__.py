"""``formulation: variable_structure``: m arms holding one object that slides on a rigid
surface, by variable-structure control (002, eq. 22-37); the law is in :mod:`.law`."""
from __future__ import annotations

from ..closed_chain import read_chain
from ...keys import MAX_FORCE, Key, Range, _per_output
from ..options import ConstrainedOptions
from ..protocol import Law


class VariableStructure(Law):
    """A held object on a rigid surface: its motion coordinates on the surface and the normal
    force, by a direct law (no exact linearization)."""
    name = "variable_structure"
    formulation = "variable_structure"
    options = ConstrainedOptions
    holds_object = True
    on_surface = True
    summary = "m arms holding one object on a rigid surface, by variable-structure control (002)"
    status_words = "the sliding-mode law"  # (003's too: adaptive_sliding_mode inherits it)
    unused = {"poles": "its gains are controller.sliding", "lq": "its gains are controller.sliding"}
    keys = (
        Key("sliding", "mapping", "The sliding-mode design, one entry per output in output "
            "order (the motion coordinates, then f_n), or one number for all: s_p = e_p' + "
            "lambda e_p, s_f = lambda_f int(f_n - f_nd) (002 eq. 22; 003 eq. 38 and 42, where "
            "lambda_f is K_lambda of the force control f_nd - K_lambda (f_n - f_nd)).",
            nullable=True, default_text="002's gains", children=(
                _per_output(Key("lambda", "numbers", "Lambda (motion, 1/s) and the force entry (002: "
                                "K1 of s_f; 003: K_lambda).", sizes=("ny",), scalar=True,
                                range=Range(0, 1e6, lo_open=True), example=[20, 20, 0.01]), 20.0, 0.01),
                _per_output(Key("R", "numbers", "R of the reaching law (002 eq. 24; 003: K_d, the "
                                "motion entries).", sizes=("ny",), scalar=True, range=Range(0, 1e9),
                                example=[1000, 1000, 3000]), 1000.0, 3000.0),
                Key("epsilon", "numbers", "epsilon of the reaching law (002 eq. 24; "
                    "variable_structure).", sizes=("ny",), scalar=True, range=Range(0, 1e9),
                    default=1.0, example=1.0),
                Key("boundary", "numbers", "Delta of the boundary layer sat(s / Delta) "
                    "(variable_structure).", sizes=("ny",), scalar=True,
                    range=Range(0, 1e6, lo_open=True), default=0.005, example=0.005),
                Key("bounds", "numbers", "delta T of 002 eq. 25: bounds of the modelling errors "
                    "in each channel's generalized force, each a number or an expression of the "
                    "state: object.constraint's pose names and v_eq, a_eq, the 1-norms of r_eq' and "
                    "r_eq'' (clipped below at 0; variable_structure).", unit="N, N m",
                    sizes=("ny",), scalar=True, range=Range(0, MAX_FORCE), default=0.0,
                    example=[50, 10, 50]))),
    )
    runtime_parts = ()  # a direct law: its tick is csrc/mac_direct.inc, with no slots

    def check_simulation(self, system, sim, fail) -> None:
        if sim is None or sim.object_pose is None:
            raise fail("simulate.object_pose", "required for an object on a surface: the object's "
                       "start pose on it (there is no default)")
        super().check_simulation(system, sim, fail)

    def default_run_refusal(self, system) -> str | None:
        return "an object on a surface has no default run: give simulate.object_pose, a pose on the surface"

    def plant_sensors(self, plant) -> int:
        # f_n (f_n1 ... f_nk with k constraints), read at the state under the torque that acts
        return int(getattr(plant, "nconstraints", 1))

    def read_options(self, rd, extra, context):
        # the held object's chain as closed_chain reads it (controller.sliding is read_surface's)
        read_chain(self, rd, extra, context)
        return super().read_options(rd, extra, context)

    def read_surface(self, rd, extra, context) -> None:
        # controller.sliding (002 eq. 22-25, 002's gains by default): pole placement and the
        # LQ loop are not this law's
        read_sliding(self, rd, extra, context)


def read_sliding(law: Law, rd, extra, context, **kw) -> None:
    """``controller.sliding`` as a surface law reads it (:func:`.keys.read_sliding`; `kw`: its
    options, e.g. ``check``)."""
    from .keys import read_sliding as read  # describe's reader: loaded when a file is read

    read(law, rd, extra, context, **kw)


LAW = VariableStructure()
