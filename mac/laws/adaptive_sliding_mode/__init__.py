"""``formulation: adaptive_sliding_mode``: m arms holding one object that slides on a rigid
surface, by adaptive sliding mode (003, eq. 35-43); the law is in :mod:`.law`."""
from __future__ import annotations

from ...keys import Key, Range
from ..variable_structure import VariableStructure, read_sliding


class AdaptiveSlidingMode(VariableStructure):
    """The surface law of 003: adaptive sliding mode with the inertial-parameter regressor."""
    name = "adaptive_sliding_mode"
    formulation = "adaptive_sliding_mode"
    summary = "the same by adaptive sliding mode with the regressor (003, eq. 35-43)"
    keys = VariableStructure.keys + (
        Key("adaptation", "mapping", "The adaptive sliding mode's parameter estimates beta_i >= "
            "|alpha_i| (003 eq. 40-41): beta_i' = gamma |sigma_i|, sigma = Y1' L s, kept within "
            "[0, bounds x the model's |alpha_i|] (a projection); they start at the model's "
            "|alpha_i| and reset restores that.",
            nullable=True, children=(
                Key("gamma", "number", "eta of 003 eq. 41, every parameter.", range=Range(0, 1e9),
                    default=1.0, example=10.0),
                Key("bounds", "number", "The projection's bound, relative to the model's "
                    "parameter magnitudes.", range=Range(1, 1e6), default=3.0, example=2.0),
                Key("boundary", "number", "epsilon of sat(sigma_i / epsilon) in place of sgn "
                    "(003, remark 4).", range=Range(0, 1e6, lo_open=True), default=1.0,
                    example=0.5),
                Key("force_integral", "number", "K_I of an integral term in the force control, "
                    "f_nd - K_lambda (f_n - f_nd) - K_I int(f_n - f_nd) (mac's addition: 003's eq. "
                    "42 leaves a bounded force error, eq. 53); 0: 003's law.", unit="1/s",
                    range=Range(0, 1e6), default=0.0, example=300.0))),
    )

    def read_surface(self, rd, extra, context) -> None:
        """``controller.sliding`` without the reaching law's boundary layer, then
        ``controller.adaptation`` (003 eq. 40-41)."""
        from .keys import read_adaptation, refuse_boundary_layer  # describe's reader: when a file is read

        if context.object.constraint.k > 1:  # (003's force control and its Property 3.2 are for one surface)
            raise rd.fail("object.constraint.surfaces", "expected one constraint for formulation "
                          "adaptive_sliding_mode (003's law has one normal force); k > 1 constraints are "
                          "variable_structure's, or give surface")
        if context.object.constraint.timed:  # (its law has no time input: a surface at rest)
            raise rd.fail("object.constraint.surface", "expected a surface at rest (no t) for formulation "
                          "adaptive_sliding_mode; a moving surface Phi(p, t) is variable_structure's")
        read_sliding(self, rd, extra, context, check=refuse_boundary_layer)
        read_adaptation(rd, extra)


LAW = AdaptiveSlidingMode()
