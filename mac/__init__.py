"""mac: compile robot-arm descriptions into nonlinear-feedback controllers in C.

The method is the nonlinear feedback of Tarn, Bejczy and Yun: the arm dynamics are feedback
linearized and output decoupled by ``tau = alpha(x) + beta(x) v`` and ``z = T(x)``, then each
decoupled channel is stabilized by pole placement and corrected by an LQ optimal loop.

Pipeline, one module (or sub-package) per stage:

1. :mod:`mac.describe`  -- parse the system file (YAML) and its DH tables / URDFs into plain data
2. :mod:`mac.model`     -- CasADi SX kinematics and dynamics (CRBA, Newton-Euler), outputs y = h(x),
                           the closed chain and its constraint surface; ``mac.regressor`` the
                           dynamics linear in the inertial parameters (003)
3. ``mac.linearize``    -- Lie derivatives, relative degrees, A(x), alpha(x), beta(x), T(x);
   ``mac.laws``         -- one module per control law (task_space, closed_chain, leader_follower,
                           variable_structure, adaptive_sliding_mode, ...) that builds the
                           feedback with the engine (or, for the sliding laws, the input
                           directly), looked up in one registry
4. ``mac.design``       -- pole placement, LQ error corrector, command generator, planner
5. ``mac.emit``         -- C99 source from CasADi code generation plus the runtime in ``csrc/``
6. ``mac.build``        -- compile the C into a Python extension / static library
7. :mod:`mac.harness`   -- Pinocchio reference, verification, closed-loop simulation, benchmarks
"""
__version__ = "0.1.0"

# The public names load their modules on first use (PEP 562), so that ``import mac`` and
# ``mac --help`` do not pay for CasADi, SymPy, SciPy and python-control up front.
_EXPORTS = {
    "DescribeError": "describe", "System": "describe", "load_system": "describe",
    "Model": "model", "build_model": "model", "closure": "model",
    "BuildError": "build", "Controller": "build", "load": "build",
    "compile": "compiler",
}

__all__ = ["DescribeError", "System", "load_system", "Model", "build_model", "BuildError",
           "Controller", "closure", "compile", "load", "__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mac' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
