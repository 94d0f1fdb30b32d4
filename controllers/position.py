"""Per-axis joint position control: the STEP mode of the board and the thesis's way of pointing.

Each axis: PID on the encoder angle (derivative from the encoder rate, so no derivative kick on a
set-point step), gains placed for a second-order response of natural frequency `bandwidth_hz` and
damping `damping` on the axis inertia (kp = J·ωn², kd = 2ζωn·J, ki = kp·ωn·`integral_ratio`), and
friction feed-forward at the measured relative rate. Plain floats; one `update` per frame.

With the joints' mass matrix M (`mass_matrix`), the tuned law is decoupled: each axis's PID output
is read as an acceleration command (÷ its J) and the torques are M times those. OE and IE are
parallel, and with per-joint gains alone their differential mode runs at 3.1× the design
bandwidth (46 Hz for 15 Hz): too fast for 250 Hz encoder estimates, it limit-cycled through the
wire (11–21 % overshoot, never settled).

Laws, for comparison with the thesis (`law=`): "pid" (the gains above, the tuned default),
"thesis_pid" (the thesis's manually tuned gains, Table 5.1) and "smc" (sliding mode with a tanh
boundary layer, surface slope λ = ωn, switching gain above the axis's static friction).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from controllers.pid import Pid, PidGains
from controllers.smc import Smc, SmcParams
from controllers.stabilizer import AxisModel

LAWS = ("pid", "thesis_pid", "smc")

THESIS_MANUAL_PID: tuple[tuple[float, float, float], ...] = (
    (25.0, 30.0, 15.0),
    (30.0, 20.0, 5.0),
    (70.0, 50.0, 15.0),
    (50.0, 40.0, 15.0),
)
"""Table 5.1 (Kp, Ki, Kd) for OA, OE, IE, IA, read as N·m/rad, N·m/(rad·s), N·m·s/rad."""


@dataclass(frozen=True)
class PositionGains:
    bandwidth_hz: float = 15.0
    damping: float = 1.0
    integral_ratio: float = 0.02
    """A slow integrator: it removes the offset that static friction leaves without adding
    overshoot (0.1 gave 6–11 % overshoot and stick-slip hunting on the plant)."""
    friction_feedforward: bool = True
    stick_band_rad_s: float = 1e-3
    smc_boundary_rad_s: float = 0.5
    """SMC boundary-layer width φ."""


def pid_gains_for(axis: AxisModel, g: PositionGains) -> PidGains:
    """The PID gains of one axis for these targets (see module docstring)."""
    wn = 2 * math.pi * g.bandwidth_hz
    kp = axis.inertia_kgm2 * wn * wn
    lim = axis.torque_limit_nm if math.isfinite(axis.torque_limit_nm) else None
    return PidGains(
        kp=kp,
        ki=kp * wn * g.integral_ratio,
        kd=2 * g.damping * wn * axis.inertia_kgm2,
        output_limit_nm=lim,
    )


def smc_params_for(axis: AxisModel, g: PositionGains) -> SmcParams:
    """SMC of one axis: λ = ωn, k a quarter of the torque limit (and above the static
    friction), φ from the gains."""
    lim = axis.torque_limit_nm if math.isfinite(axis.torque_limit_nm) else None
    return SmcParams(
        lambda_per_s=2 * math.pi * g.bandwidth_hz,
        k_switch_nm=max(1.5 * axis.static_nm + 1.0, 0.25 * (lim or 4 * axis.static_nm)),
        phi=g.smc_boundary_rad_s,
        inertia_kgm2=axis.inertia_kgm2,
        viscous_nms=axis.viscous_nms_per_rad,
        output_limit_nm=lim,
    )


class PositionController:
    """Four joint position loops, OA, OE, IE, IA."""

    def __init__(
        self,
        axes: tuple[AxisModel, AxisModel, AxisModel, AxisModel],
        gains: PositionGains | None = None,
        dt: float = 1e-3,
        law: str = "pid",
        mass_matrix: Sequence[Sequence[float]] | None = None,
    ) -> None:
        if law not in LAWS:
            raise ValueError(f"unknown position law {law!r}; known: {', '.join(LAWS)}")
        self.axes = axes
        self.gains = g = gains or PositionGains()
        self.dt = dt
        self.law = law
        if law == "thesis_pid":
            self.pids = [
                Pid(PidGains(kp, ki, kd, output_limit_nm=pid_gains_for(a, g).output_limit_nm), dt)
                for (kp, ki, kd), a in zip(THESIS_MANUAL_PID, axes, strict=True)
            ]
        else:
            self.pids = [Pid(pid_gains_for(a, g), dt) for a in axes]
        self.smcs = [Smc(smc_params_for(a, g), dt) for a in axes]
        self._prev: list[float] | None = None
        self._decouple: list[list[float]] | None = None
        if mass_matrix is not None and law == "pid":
            if len(mass_matrix) != 4 or any(len(row) != 4 for row in mass_matrix):
                raise ValueError("mass_matrix must be 4×4 (OA, OE, IE, IA)")
            self._decouple = [
                [float(mass_matrix[r][c]) / axes[c].inertia_kgm2 for c in range(4)]
                for r in range(4)
            ]

    def reset(self) -> None:
        for p in self.pids:
            p.reset()
        for c in self.smcs:
            c.reset()
        self._prev = None

    def update(
        self,
        setpoints_rad: list[float],
        encoders_rad: list[float],
        encoder_rates_rad_s: list[float] | None = None,
    ) -> list[float]:
        """Torque commands [N·m] that drive each joint to its set point [rad]; joint rates are
        the drives' estimates if given, else differences of the encoder angles."""
        prev = self._prev if self._prev is not None else encoders_rad
        self._prev = list(encoders_rad)
        g = self.gains
        smc = self.law == "smc"
        law, ff = [], []
        for i, axis in enumerate(self.axes):
            if encoder_rates_rad_s is None:
                v = (encoders_rad[i] - prev[i]) / self.dt
            else:
                v = encoder_rates_rad_s[i]
            if smc:
                law.append(self.smcs[i].update(encoders_rad[i] - setpoints_rad[i], v, 0.0, v))
                ff.append(0.0)
            else:
                law.append(self.pids[i].update(setpoints_rad[i] - encoders_rad[i], -v))
                ff.append(axis.friction(v, g.stick_band_rad_s) if g.friction_feedforward else 0.0)
        if self._decouple is not None:
            law = [sum(m * u for m, u in zip(row, law, strict=True)) for row in self._decouple]
        out = []
        for axis, tau, f in zip(self.axes, law, ff, strict=True):
            lim = axis.torque_limit_nm
            out.append(max(-lim, min(lim, tau + f)))
        return out
