"""Cascaded inertial LOS stabilization from the camera FOG and the joint encoders.

As real LOS systems do it:
- Inner gimbals (IE for pitch, IA for yaw) close a rate loop on the FOG's inertial rate about their
  own axis (PI, crossover set by `rate_crossover_hz`), under an outer loop on the inertial LOS
  angle (P, `angle_bandwidth_hz`), estimated by integrating the FOG (`AttitudeIntegrator`).
- Friction feed-forward on the inner gimbals uses the relative rate the joint must take to cancel
  the camera's motion, v_des = v_rel − ω_axis (encoder rate minus inertial rate), so that the motor
  breaks static friction as the base starts to drag the camera, not after the error has grown.
- Outer gimbals (OE, OA) follow the inner gimbals' relative angles to keep them centred (PD on
  the inner joint angle, `outer_bandwidth_hz`), with friction feed-forward on their own rate.

Plain floats throughout: it runs once per gyro frame. Units: rad, rad/s, N·m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.attitude import AttitudeIntegrator, quat_from_gimbal

OA, OE, IE, IA = range(4)


@dataclass(frozen=True)
class AxisModel:
    """What the board knows of one axis: effective inertia and identified Karnopp friction."""

    inertia_kgm2: float
    coulomb_nm: float = 0.0
    static_nm: float = 0.0
    stribeck_rad_s: float = 1.0
    viscous_nms_per_rad: float = 0.0
    torque_limit_nm: float = math.inf

    def friction(self, v: float, band: float, ramp: float = 0.0) -> float:
        """Friction torque [N·m] to feed forward at relative rate v [rad/s]: 0 inside ±band,
        growing linearly to the full Karnopp value over the next `ramp` rad/s (a sign that
        chatters on rate noise near a reversal pumps energy into the stick-slip)."""
        a = abs(v)
        if a <= band:
            return 0.0
        dry = self.coulomb_nm + (self.static_nm - self.coulomb_nm) * math.exp(
            -((v / self.stribeck_rad_s) ** 2)
        )
        if ramp > 0.0 and a < band + ramp:
            dry *= (a - band) / ramp
        return math.copysign(dry, v) + self.viscous_nms_per_rad * v


@dataclass(frozen=True)
class StabilizerGains:
    rate_crossover_hz: float = 35.0
    pi_zero_ratio: float = 0.25
    """PI zero at this fraction of the rate-loop crossover."""
    angle_bandwidth_hz: float = 10.0
    outer_bandwidth_hz: float = 8.0
    outer_damping: float = 0.8
    outer_integral_ratio: float = 0.2
    """Integral of the outer loop, its zero at this fraction of the outer bandwidth: a PD alone
    leaves the inner gimbal off centre by static friction / stiffness (tens of mrad with the
    real-time gains), and the outer gimbal then breaks away late, with a jolt."""
    friction_feedforward: bool = True
    stick_band_rad_s: float = 1e-3
    outer_ff_ramp_rad_s: float = 0.02
    """The outer feed-forward grows to its full value over this much rate (rad/s). A sharp sign
    helps the inner gimbals (their friction steps are what the LOS sees: a ramp of 1 mrad/s took
    disturbance 1 from 320 to 2081 µrad p-p); on the outer ones it jolted at each reversal."""
    ff_lead_s: float = 0.003
    """Friction feed-forward evaluated this far ahead on the desired relative rate's slope, to
    make up for the gyro's latency and the loop's delay (3 ms: FOG 1.3 ms + its filter + one
    frame to the command + current loop). On disturbance 1 it took the LOS pitch error from 837
    to 252 µrad p-p."""

    @classmethod
    def for_loop_delay(
        cls, delay_s: float, phase_margin_deg: float = 34.0, pi_zero_ratio: float = 0.25
    ) -> StabilizerGains:
        """Gains for a rate loop whose total delay (gyro latency, frame, command to torque) is
        `delay_s`: the crossover where 1/(J·s), the PI's lag and the delay leave the phase margin,
        with the angle and outer loops scaled from it. The default gains are this design at the
        lockstep bench's 3.3 ms; a board behind a slower link needs lower gains, not luck."""
        lag_deg = 90.0 - math.degrees(math.atan(pi_zero_ratio)) - phase_margin_deg
        fc = lag_deg / (360.0 * delay_s)
        return cls(
            rate_crossover_hz=fc,
            pi_zero_ratio=pi_zero_ratio,
            angle_bandwidth_hz=fc * 10.0 / 35.0,
            outer_bandwidth_hz=fc * 8.0 / 35.0,
        )


LOOP_DELAY_S = 0.0033
"""The rate loop's delay on a bench in lockstep: FOG latency 1.3 ms and its filter, one frame to
the command, the current loop. The default gains are designed for it."""


class CascadedStabilizer:
    """Holds the LOS at a commanded inertial (pitch, yaw); one `update` per gyro frame."""

    def __init__(
        self,
        axes: tuple[AxisModel, AxisModel, AxisModel, AxisModel],
        gains: StabilizerGains | None = None,
        dt: float = 1e-3,
    ) -> None:
        self.axes = axes
        self.gains = g = gains or StabilizerGains()
        self.dt = dt
        wc = 2 * math.pi * g.rate_crossover_hz
        self._kr = [axes[i].inertia_kgm2 * wc for i in range(4)]
        self._ki = [k * wc * g.pi_zero_ratio for k in self._kr]
        self._ka = 2 * math.pi * g.angle_bandwidth_hz
        wo = 2 * math.pi * g.outer_bandwidth_hz
        self._kpo = {OE: axes[OE].inertia_kgm2 * wo * wo, OA: axes[OA].inertia_kgm2 * wo * wo}
        self._kdo = {
            OE: 2 * g.outer_damping * wo * axes[OE].inertia_kgm2,
            OA: 2 * g.outer_damping * wo * axes[OA].inertia_kgm2,
        }
        self._kio = {k: kp * wo * g.outer_integral_ratio for k, kp in self._kpo.items()}
        self.attitude: AttitudeIntegrator | None = None
        self._integral = [0.0] * 4
        self._prev: list[float] | None = None
        self._v_des: list[float | None] = [None] * 4
        self._slope = [0.0] * 4
        self._since = [0.0] * 4

    def arm(self, encoders_rad: list[float]) -> None:
        """Start from the attitude the encoders give on a level base; clear the integrators."""
        self.attitude = AttitudeIntegrator(quat_from_gimbal(*encoders_rad))
        self._integral = [0.0] * 4
        self._prev = list(encoders_rad)

    def los(self) -> tuple[float, float]:
        """Estimated inertial LOS (pitch, yaw) [rad]."""
        if self.attitude is None:
            return (0.0, 0.0)
        return self.attitude.los()

    def update(
        self,
        gyro_rad_s: list[float],
        encoders_rad: list[float],
        los_cmd_rad: tuple[float, float] = (0.0, 0.0),
        encoder_rates_rad_s: list[float] | None = None,
        encoder_fresh: list[bool] | None = None,
    ) -> list[float]:
        """Torque commands [N·m] OA, OE, IE, IA for this frame's gyro rates (camera frame) and
        encoder angles; joint rates are the drives' estimates if given, else differences."""
        if self.attitude is None or self._prev is None:
            self.arm(encoders_rad)
        assert self.attitude is not None and self._prev is not None
        dt, g, axes = self.dt, self.gains, self.axes
        wx, wy, wz = gyro_rad_s
        self.attitude.update(wx, wy, wz, dt)
        if encoder_rates_rad_s is None:
            v = [(encoders_rad[i] - self._prev[i]) / dt for i in range(4)]
        else:
            v = list(encoder_rates_rad_s)
        self._prev = list(encoders_rad)
        pitch, yaw = self.attitude.los()
        ia = encoders_rad[IA]
        w_ie = wx * math.sin(ia) + wy * math.cos(ia)
        out = [0.0] * 4
        for axis, rate, err in ((IE, w_ie, los_cmd_rad[0] - pitch), (IA, wz, los_cmd_rad[1] - yaw)):
            e = self._ka * err - rate
            m = axes[axis]
            lim = m.torque_limit_nm
            integ = self._integral[axis] + self._ki[axis] * e * dt
            integ = max(-lim, min(lim, integ))
            self._integral[axis] = integ
            tau = self._kr[axis] * e + integ
            if g.friction_feedforward:
                v_des = v[axis] - rate
                if encoder_fresh is None:
                    prev = self._v_des[axis]
                    self._v_des[axis] = v_des
                    slope = (v_des - prev) / dt if prev is not None else 0.0
                else:
                    self._since[axis] += dt
                    if encoder_fresh[axis]:
                        prev = self._v_des[axis]
                        if prev is not None:
                            self._slope[axis] = (v_des - prev) / self._since[axis]
                        self._v_des[axis] = v_des
                        self._since[axis] = 0.0
                    slope = self._slope[axis]
                tau += m.friction(v_des + g.ff_lead_s * slope, g.stick_band_rad_s)
            out[axis] = max(-lim, min(lim, tau))
        for axis, inner in ((OE, IE), (OA, IA)):
            m = axes[axis]
            lim = m.torque_limit_nm
            integ = self._integral[axis] + self._kio[axis] * encoders_rad[inner] * dt
            integ = max(-lim, min(lim, integ))
            self._integral[axis] = integ
            tau = self._kpo[axis] * encoders_rad[inner] + self._kdo[axis] * v[inner] + integ
            if g.friction_feedforward:
                tau += m.friction(v[axis] + v[inner], g.stick_band_rad_s, g.outer_ff_ramp_rad_s)
            out[axis] = max(-lim, min(lim, tau))
        return out
