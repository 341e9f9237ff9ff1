"""Published numbers the harness prints beside its own.

Table 1 of seed 001 (Bejczy & Tarn, *Robot control as a system control problem*): one PUMA
560 along a planned trajectory, dynamic-model parameter errors 0 to 30 %, max position and
velocity errors with and without the optimal error-correcting (LQ) loop.  The OCR of the
table is rough: the column order of the signs follows the header as printed
(0, -5, +5, -10, +10, -20, +20, -30, +30 %), the value read as "3.~O" is 3.10 and
"o1.6ol .1 .65" is 4.64, 4.65 (consistent with the errors growing linearly with the
parameter error, as every other column does).
"""
from __future__ import annotations

__all__ = ["TABLE1", "table1_row"]

TABLE1 = {
    "errors": (0.0, -0.05, 0.05, -0.10, 0.10, -0.20, 0.20, -0.30, 0.30),
    "position_with_lq_mm": (0.008, 0.23, 0.23, 0.46, 0.46, 0.91, 0.91, 1.37, 1.37),
    "position_without_lq_mm": (0.027, 0.77, 0.77, 1.55, 1.55, 3.10, 3.10, 4.64, 4.65),
    "velocity_with_lq_mm_s": (0.024, 0.099, 0.084, 0.19, 0.17, 0.36, 0.35, 0.54, 0.53),
    "velocity_without_lq_mm_s": (0.053, 0.32, 0.30, 0.61, 0.61, 1.21, 1.21, 1.81, 1.82),
}


def table1_row(error: float) -> dict | None:
    """The paper's numbers for a parameter error (None when the paper has no such column)."""
    for i, e in enumerate(TABLE1["errors"]):
        if abs(e - error) < 1e-9:
            return {k: v[i] for k, v in TABLE1.items() if k != "errors"}
    return None
