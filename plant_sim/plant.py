"""The plant: MuJoCo gimbal on a servoed 6-DOF base, with friction, motors and sensors.

A clock steps it one tick at a time (`step(torques)`): the torque commands of the four drives go
in, the sensor samples and the truth of that tick come out. A tick is one gyro output period
(`tick_rate_hz`, 1 kHz by default) and holds `physics_rate_hz / tick_rate_hz` MuJoCo steps. The
plant knows nothing of wires, Zenoh or controllers. A seed makes a run repeatable.

Frames: the world frame is inertial and local-level, x north, y west, z up (NWU); the base
profile gives the deck's pose in it. The camera site's x axis is the boresight; its frame is the
FOG's sensor frame. Joint angles are relative (child to parent), in the order OA, OE, IE, IA.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from plant_sim.encoder import EncoderParams, quantize_angles_fast
from plant_sim.fog import EARTH_RATE_RAD_S, AccelModel, AccelParams, FogModel, FogParams
from plant_sim.gimbal_params import JOINTS, GimbalParams
from plant_sim.mjcf import (
    BASE_JOINTS,
    MJCF_BASE_ORDER,
    N_BASE_ACTUATORS,
    BaseServoGains,
    build_mjcf,
)
from plant_sim.profiles import BaseMotion, Profile, Still

N_JOINTS = len(JOINTS)
_PROFILE_COL = [BASE_JOINTS.index(n) for n in MJCF_BASE_ORDER]
"""Profile column (x, y, z, roll, pitch, yaw) of each base joint in MJCF order."""
_POSE_FROM_MJCF = [MJCF_BASE_ORDER.index(n) for n in BASE_JOINTS]
_Z = MJCF_BASE_ORDER.index("base_z")

REF_BLOCK_S = 0.5
"""Base references are sampled from the profile this many seconds at a time (vectorized)."""


@dataclass(frozen=True)
class PlantConfig:
    """What a plant is built from. Defaults: the thesis gimbal, 2 kHz physics, 1 kHz ticks."""

    gimbal: GimbalParams = field(default_factory=GimbalParams)
    servo: BaseServoGains = field(default_factory=BaseServoGains)
    tick_rate_hz: float = 1000.0
    stribeck: bool = True
    """Modulate the dry-friction bound by the Stribeck curve (off: constant Fs)."""
    fog: FogParams = field(default_factory=FogParams)
    accel: AccelParams = field(default_factory=AccelParams)
    encoder: EncoderParams = field(default_factory=EncoderParams)
    earth_rate: bool = False
    """Add the Earth's rotation to what the FOG senses (the simulated world frame is local-level
    and otherwise treated as inertial)."""
    latitude_rad: float = math.radians(39.89)
    """Latitude of the bench for the Earth rate (default: Ankara, where the thesis was done)."""
    seed: int = 0
    """Seeds the FOG and accelerometer noise; the same seed gives the same run."""

    @classmethod
    def ideal_sensors(cls, **kw) -> PlantConfig:
        """Sensors with every error term off: FOG output = true camera rate, exact encoders."""
        return cls(
            fog=FogParams.ideal(),
            accel=AccelParams.ideal(),
            encoder=EncoderParams(counts_per_turn=2**52),
            **kw,
        )

    @property
    def substeps(self) -> int:
        n = self.gimbal.physics_rate_hz / self.tick_rate_hz
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise ValueError(
                f"physics rate {self.gimbal.physics_rate_hz} Hz must be a whole multiple of the "
                f"tick rate {self.tick_rate_hz} Hz"
            )
        return round(n)


@dataclass(slots=True)
class PlantTick:
    """Sensor samples and truth at the end of one tick. SI units; frames as named."""

    t_s: float
    camera_rate_true_rad_s: np.ndarray
    """Mean inertial angular rate of the camera over the tick, camera (FOG sensor) frame."""
    camera_specific_force_mps2: np.ndarray
    """Specific force at the camera at the end of the tick, camera frame."""
    joint_angle_rad: np.ndarray
    """True relative joint angles OA, OE, IE, IA."""
    joint_rate_rad_s: np.ndarray
    torque_applied_nm: np.ndarray
    """Torque the motors delivered during the tick's last physics step, after current-loop lag
    and saturation, per joint."""
    los_pitch_rad: float
    """LOS pitch: the boresight's rotation about the inertial y axis (right-hand rule, the sign
    of the OE and IE joints, so positive tips the boresight down), atan2(−b_z, √(b_x² + b_y²))."""
    los_yaw_rad: float
    """LOS yaw: the boresight's rotation about the inertial z axis (positive towards +y),
    atan2(b_y, b_x). Holding the LOS at zero is holding the boresight along inertial x."""
    base_pose: np.ndarray
    """Deck pose x, y, z [m], roll, pitch, yaw [rad] as simulated."""
    base_pose_ref: np.ndarray
    """The profile's pose at t_s."""
    deck_rate_rad_s: np.ndarray
    """Inertial angular rate of the deck in the deck frame: the disturbance truth."""
    fog_rate_rad_s: np.ndarray
    """What the FOG outputs for this tick (rad/s, camera/sensor frame): the true rate through
    its error model, with its latency."""
    accel_mps2: np.ndarray
    """What the accelerometers output (m/s², camera frame)."""
    temperature_c: float
    encoder_angle_rad: np.ndarray
    """What the joint encoders report, OA, OE, IE, IA (quantized true angles)."""


class Plant:
    """One gimbal on one base. `step` advances a tick; `reset` starts over."""

    def __init__(self, config: PlantConfig | None = None, profile: Profile | None = None) -> None:
        self.config = config or PlantConfig()
        self.profile = profile or Still()
        self.substeps = self.config.substeps
        self.xml = build_mjcf(self.config.gimbal, self.config.servo)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt = float(m.opt.timestep)
        self._base_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in MJCF_BASE_ORDER])
        joint_q = [int(m.jnt_qposadr[m.joint(j).id]) for j in JOINTS]
        joint_d = [int(m.jnt_dofadr[m.joint(j).id]) for j in JOINTS]
        motors = [int(m.actuator(f"{j}_motor").id) for j in JOINTS]
        base_act = [
            int(m.actuator(f"{n}_{k}").id) for k in ("pos", "vel", "acc") for n in MJCF_BASE_ORDER
        ]
        if (
            base_act != list(range(N_BASE_ACTUATORS))
            or motors != list(range(N_BASE_ACTUATORS, N_BASE_ACTUATORS + N_JOINTS))
            or joint_d != list(range(joint_d[0], joint_d[0] + N_JOINTS))
            or joint_q != list(range(joint_q[0], joint_q[0] + N_JOINTS))
        ):
            raise AssertionError("MJCF layout changed: actuators or gimbal dofs not contiguous")
        self._jq = slice(joint_q[0], joint_q[0] + N_JOINTS)
        self._jd = slice(joint_d[0], joint_d[0] + N_JOINTS)
        self._motors = slice(N_BASE_ACTUATORS, N_BASE_ACTUATORS + N_JOINTS)
        self._base_ctrl = slice(0, N_BASE_ACTUATORS)
        self._camera_site = m.site("camera").id
        carried_kg = float(m.body_subtreemass[m.body("base_z").id])
        self._z_gravity_ff = (
            carried_kg * self.config.gimbal.gravity_mps2 / self.config.servo.armature
        )
        """Acceleration-channel offset that holds up the weight on the vertical slide."""
        self._sens = {}
        for name in ("camera_gyro", "camera_accel", "deck_gyro"):
            sid = m.sensor(name).id
            self._sens[name] = slice(m.sensor_adr[sid], m.sensor_adr[sid] + m.sensor_dim[sid])
        fr = self.config.gimbal.friction
        self._fc = np.array([fr[j].coulomb_nm for j in JOINTS])
        self._fs = np.array([fr[j].static_nm for j in JOINTS])
        self._dfs = self._fs - self._fc
        self._inv_vs = 1.0 / np.array([fr[j].stribeck_rad_s for j in JOINTS])
        self._fc_l = self._fc.tolist()
        self._dfs_l = self._dfs.tolist()
        self._inv_vs_l = self._inv_vs.tolist()
        self._rate_sum = np.zeros(3)
        self._gyro = self._sens["camera_gyro"]
        d = self.data
        self._gyro_view = d.sensordata[self._gyro]
        self._motor_ctrl = d.ctrl[self._motors]
        self._base_ctrl_view = d.ctrl[self._base_ctrl]
        self._last_sub = self.substeps - 1
        self._xmat_view = d.site_xmat[self._camera_site]
        self._sens9_view = d.sensordata[:9]
        self._qpos_view = d.qpos
        self._jq_view = d.qpos[self._jq]
        self._jd_view = d.qvel[self._jd]
        self._torque_view = d.actuator_force[self._motors]
        self._inv_substeps = 1.0 / self.substeps
        order = ("camera_gyro", "camera_accel", "deck_gyro")
        if [self._sens[n].start for n in order] != [0, 3, 6]:
            raise AssertionError("MJCF layout changed: sensor order")
        self._base_q_pose = np.asarray(self._base_qadr)[_POSE_FROM_MJCF]
        cfg = self.config
        fog_seed, accel_seed = np.random.SeedSequence(cfg.seed).generate_state(2)
        self.fog = FogModel(cfg.fog, cfg.tick_rate_hz, seed=int(fog_seed))
        self.accel = AccelModel(cfg.accel, cfg.tick_rate_hz, seed=int(accel_seed))
        phi = cfg.latitude_rad
        self._earth_world = (
            EARTH_RATE_RAD_S * np.array([math.cos(phi), 0.0, math.sin(phi)])
            if cfg.earth_rate
            else None
        )
        """Earth rate in the world frame (x north, y west, z up), or None."""
        self._encoder = cfg.encoder
        self._torque_scale: np.ndarray | None = None
        self._base_dof = {
            n: int(m.jnt_dofadr[m.joint(f"base_{n}").id]) for n in ("roll", "pitch", "yaw")
        }
        self._friction0 = (self._fc.copy(), self._fs.copy())
        self.reset()

    # --- faults (the bench's plant faults; each holds until changed) ---------------------------

    def set_torque_scale(self, joint: int, scale: float) -> None:
        """Scale the torque reaching `joint` (0 OA … 3 IA): 0 is a lost motor or an open phase,
        1 is healthy."""
        ts = np.ones(N_JOINTS) if self._torque_scale is None else self._torque_scale
        ts[joint] = float(scale)
        self._torque_scale = None if np.all(ts == 1.0) else ts

    def set_friction_scale(self, joint: int, factor: float) -> None:
        """Coulomb and static friction of `joint` × `factor` (a dry bearing, a cable snag)."""
        fc0, fs0 = self._friction0
        self._fc[joint], self._fs[joint] = fc0[joint] * factor, fs0[joint] * factor
        self._dfs = self._fs - self._fc
        self._fc_l, self._dfs_l = self._fc.tolist(), self._dfs.tolist()
        if not self.config.stribeck:
            self.model.dof_frictionloss[self._jd] = self._fs
        else:
            self._update_friction()

    def set_joint_torque(self, joint: int, torque_nm: float) -> None:
        """A constant external torque on `joint` [N·m] (a payload imbalance about its axis, as
        a gravity torque at the operating pose), on top of the motor's."""
        self.data.qfrc_applied[self._jd.start + joint] = float(torque_nm)

    def kick_base(self, about: str, rate_rad_s: float) -> None:
        """A shock: the base's angular rate about its `about` axis (roll, pitch, yaw) jumps by
        `rate_rad_s` [rad/s] now; the platform's servo then brings it back to its profile."""
        self.data.qvel[self._base_dof[about]] += float(rate_rad_s)

    # --- run control ---------------------------------------------------------------------------

    def reset(self, joint_angles_rad: np.ndarray | None = None) -> None:
        """Back to t = 0: base on the profile's initial pose, gimbal at rest at the given angles."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.step_index = 0
        self._ref_start = 0
        self._ref_block = np.zeros((0, N_BASE_ACTUATORS))
        self._ref_len = 0
        self._ref_pose = np.zeros((0, 6))
        first = self.profile.sample(np.array([0.0]))
        d.qpos[self._base_qadr] = first.pos[0, _PROFILE_COL]
        d.qvel[self._base_qadr] = first.vel[0, _PROFILE_COL]
        if joint_angles_rad is not None:
            d.qpos[self._jq] = np.asarray(joint_angles_rad, dtype=float)
        m.dof_frictionloss[self._jd] = self._fs
        mujoco.mj_forward(m, d)
        self._fill_refs(0)
        self.fog.reset()
        self.accel.reset()

    def joint_mass_matrix(self) -> np.ndarray:
        """The gimbal joints' block of the joint-space mass matrix at the current pose [kg·m²],
        rows and columns OA, OE, IE, IA. OE and IE are parallel: their coupling (0.164 against
        0.205 and 0.164 on the diagonal) is what a per-joint loop must not ignore."""
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[self._jd, self._jd].copy()

    def joint_inertias(self) -> np.ndarray:
        """Effective inertia of each gimbal joint at the current pose [kg·m²], OA, OE, IE, IA:
        the joint-space mass matrix diagonal (each joint alone moving, the others held)."""
        return np.diag(self.joint_mass_matrix()).copy()

    @property
    def t_s(self) -> float:
        return self.step_index * self.dt

    def step(self, torque_cmd_nm: np.ndarray | list[float]) -> PlantTick:
        """Advance one tick with these drive torque commands [N·m], OA, OE, IE, IA.

        Each physics step is MuJoCo's split step in the order step2 (actuation, constraints,
        integration) then step1 (kinematics and sensors of the new state), so that the sensors
        and the LOS truth read at the end of the tick belong to the state at the end of the tick.
        The dry-friction bound follows the Stribeck curve of the velocity at the end of the
        previous tick (1 ms at the default rate; the curve's velocity scale is ~2.8 rad/s).
        """
        m, d = self.model, self.data
        self._motor_ctrl[:] = torque_cmd_nm
        if self._torque_scale is not None:
            self._motor_ctrl *= self._torque_scale
        gyro, rate_sum, base_ctrl = self._gyro_view, self._rate_sum, self._base_ctrl_view
        rate_sum[:] = 0.0
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for sub in range(self.substeps):
            i = self.step_index - self._ref_start
            if i >= self._ref_len:
                self._fill_refs(self.step_index)
                i = 0
            base_ctrl[:] = self._ref_block[i]
            step2(m, d)
            if sub == self._last_sub and self.config.stribeck:
                self._update_friction()
            step1(m, d)
            self.step_index += 1
            rate_sum += gyro
        rate_sum *= self._inv_substeps
        return self._tick(rate_sum.copy())

    def _update_friction(self) -> None:
        v = self.data.qvel[self._jd].tolist()
        self.model.dof_frictionloss[self._jd] = [
            c + s * math.exp(-((x * iv) ** 2))
            for x, c, s, iv in zip(v, self._fc_l, self._dfs_l, self._inv_vs_l, strict=True)
        ]

    # --- internals -----------------------------------------------------------------------------

    def _fill_refs(self, k0: int) -> None:
        """Controls for steps k0 … k0 + n − 1 (each from t_k to t_k+1), from the profile.

        They match MuJoCo's semi-implicit Euler step (velocity first, then position with the new
        velocity), in which the velocity over a step is the secant of the positions: position
        q(t_k), velocity the secant of the previous step (the state's velocity when on the
        trajectory) and acceleration the second difference of q. A base on its trajectory then
        stays on it, and the PD terms only correct disturbances (the gimbal's reaction).
        """
        n = max(1, round(REF_BLOCK_S / self.dt))
        t = (k0 - 1 + np.arange(n + 2)) * self.dt
        motion: BaseMotion = self.profile.sample(t)
        q = motion.pos[:, _PROFILE_COL]
        secant = np.diff(q, axis=0) / self.dt
        acc = np.diff(secant, axis=0) / self.dt
        acc[:, _Z] += self._z_gravity_ff
        self._ref_block = np.ascontiguousarray(np.concatenate([q[1:-1], secant[:-1], acc], axis=1))
        self._ref_pose = motion.pos[1:]
        self._ref_start = k0
        self._ref_len = n

    def _tick(self, mean_rate: np.ndarray) -> PlantTick:
        xmat = self._xmat_view
        bx, by, bz = xmat[0], xmat[3], xmat[6]
        sd = self._sens9_view.copy()
        sensed = mean_rate
        if self._earth_world is not None:
            sensed = mean_rate + xmat.reshape(3, 3).T @ self._earth_world
        angles = self._jq_view.copy()
        encoders = quantize_angles_fast(angles.tolist(), self._encoder)
        return PlantTick(
            self.step_index * self.dt,
            mean_rate,
            sd[3:6],
            angles,
            self._jd_view.copy(),
            self._torque_view.copy(),
            math.atan2(-bz, math.hypot(bx, by)),
            math.atan2(by, bx),
            self._qpos_view[self._base_q_pose],
            self._ref_pose[self.step_index - self._ref_start],
            sd[6:9],
            self.fog.sample(sensed),
            self.accel.sample(sd[3:6]),
            self.fog.temperature_c,
            np.array(encoders),
        )
