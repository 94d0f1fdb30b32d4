"""The thesis's results (DATA.md, Tables 5.3–5.6), for the report's side-by-side comparison.

One source of truth for these numbers; SI where the thesis gives units (settling in s, angles in
rad), percentages as given. Columns: the thesis's manual PID (Table 5.1 gains), SMC, and the
automatically tuned PID (MATLAB's tuner, Table 5.2).
"""

from __future__ import annotations

CONTROLLERS = ("manual PID", "SMC", "auto PID")

STEP: dict[str, dict[str, tuple[float, float]]] = {
    "oa": {"manual PID": (0.8, 9.0), "SMC": (0.1, 5.0), "auto PID": (0.038, 0.0)},
    "oe": {"manual PID": (0.32, 6.0), "SMC": (0.25, 26.0), "auto PID": (0.038, 0.0)},
    "ie": {"manual PID": (0.4, 5.0), "SMC": (0.7, 16.0), "auto PID": (0.034, 1.6)},
    "ia": {"manual PID": (0.2, 2.0), "SMC": (0.03, 0.0), "auto PID": (0.039, 0.0)},
}
"""Tables 5.3–5.4: (settling time [s], overshoot [%]) per axis and controller."""

STABILIZATION_PP_RAD: dict[str, dict[str, tuple[float, float]]] = {
    "thesis_1": {
        "manual PID": (0.013, 0.018),
        "SMC": (0.0025, 0.0023),
        "auto PID": (0.007, 0.0003),
    },
    "thesis_2": {"manual PID": (0.027, 0.016), "SMC": (0.017, 0.015), "auto PID": (0.038, 0.0002)},
    "thesis_3": {"manual PID": (0.03, 0.024), "SMC": (0.02, 0.032), "auto PID": (0.023, 0.0002)},
    "thesis_4": {"manual PID": (0.07, 0.05), "SMC": (0.04, 0.03), "auto PID": (0.025, 0.001)},
    "thesis_5": {"manual PID": (0.05, 0.03), "SMC": (0.02, 0.022), "auto PID": (0.002, 0.0002)},
}
"""Table 5.5: LOS peak-to-peak error (pitch, yaw) [rad] per disturbance and controller."""

STABILIZATION_IAE_MRAD: dict[str, dict[str, tuple[float, float]]] = {
    "thesis_1": {"manual PID": (5.4, 4.4), "SMC": (63.5, 2.5), "auto PID": (0.59, 0.093)},
    "thesis_2": {"manual PID": (0.9, 1.2), "SMC": (0.38, 0.32), "auto PID": (1.2, 0.109)},
    "thesis_3": {"manual PID": (82.8, 22.9), "SMC": (20.0, 18.0), "auto PID": (20.0, 0.137)},
    "thesis_4": {"manual PID": (114.0, 73.0), "SMC": (21.0, 9.3), "auto PID": (0.53, 0.106)},
    "thesis_5": {"manual PID": (2.5, 1.8), "SMC": (0.61, 83.0), "auto PID": (0.028, 0.113)},
}
"""Table 5.6: integral error (pitch, yaw) [mrad, as the thesis gives it] per disturbance."""
