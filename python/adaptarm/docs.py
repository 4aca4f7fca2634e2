"""The scenario format's reference, ``docs/scenario-format.md``, generated from the core.

What a field's section accepts, which kinds a ``kind`` field takes, and which fields each kind
requires or accepts come from the registry of kinds of the core (`adaptarm.kinds.registry`,
``crates/sim/src/registry.rs``); the fields that are not kinds (numbers, lists, switches) and
their defaults are in `FIELDS` here, one table for the whole format. The tests hold both to the
scenario reader (``crates/sim/src/scenario.rs``): every field the reader accepts is in `FIELDS`
and no other (the reader's own list, from the message it gives for an unknown field), each
documented default is the value validation fills in, each example validates, and the checked-in
``docs/scenario-format.md`` is what `scenario_format` writes.

Cooperative scenarios (several arms carrying one object, ``[[arms]]``) have their own sections,
`COOP_SECTIONS` and `COOP_FIELDS`, their kinds from `adaptarm.kinds.cooperative_registry` and the
same checks against the cooperative reader (``crates/sim/src/cooperative_scenario.rs``,
tests/test_cooperative_scenarios.py); the reference has them in a second part.

    python -m adaptarm.docs                  # print the reference
    python -m adaptarm.docs --write FILE     # write it (docs/scenario-format.md)
    python -m adaptarm.docs --check FILE     # exit 1 when FILE differs from it

Examples
--------
>>> from adaptarm import docs
>>> [f.key for f in docs.section_fields("initial")]
['q', 'qd', 'theta_hat']
>>> docs.used_by("controller", "kd")
{'slotine_li': 'required', 'sadegh_horowitz': 'required', 'pd_gravity': 'required', 'passivity_based': 'required'}
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from . import kinds

__all__ = [
    "COOP_FIELDS",
    "COOP_SECTIONS",
    "FIELDS",
    "SECTIONS",
    "Field",
    "Section",
    "cooperative_format",
    "cooperative_fields",
    "cooperative_used_by",
    "kind_fields",
    "main",
    "scenario_format",
    "section_fields",
    "used_by",
]

_UNSET: Any = object()


@dataclass(frozen=True)
class Section:
    """A table of a scenario file.

    Attributes
    ----------
    path : str
        Its dotted path (``""`` for the top level, ``"plant.payload"`` for a sub-table).
    required : bool
        Whether a scenario must have it.
    doc : str
        What it is for.
    """

    path: str
    required: bool
    doc: str


@dataclass(frozen=True)
class Field:
    """One field of a scenario section.

    Attributes
    ----------
    section : str
        The dotted path of its section.
    key : str
        Its name in the section.
    allowed : str
        The values it takes (for a kind field the registry's names are added).
    doc : str
        What it does.
    default : str
        The default in words, when validation fills in nothing (``""``: none, the field is
        absent unless given).
    value : Any
        The default as validation fills it in (``to_dict`` of a scenario without the field),
        when it has one; the tests check it.
    example : Any
        A value that validates (in a scenario where the fields of `needs` are set); the tests
        check it.
    needs : dict
        Other fields (dotted paths) the example needs set to validate.
    """

    section: str
    key: str
    allowed: str
    doc: str
    default: str = ""
    value: Any = _UNSET
    example: Any = _UNSET
    needs: dict[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> str:
        """The dotted path, ``section.key``."""
        return f"{self.section}.{self.key}" if self.section else self.key

    @property
    def has_value(self) -> bool:
        """Whether validation fills in a default (`value`)."""
        return self.value is not _UNSET

    @property
    def has_example(self) -> bool:
        """Whether an example is given."""
        return self.example is not _UNSET


PER_JOINT = "one number for every joint, or a list of one per joint"
PER_PARAMETER = "one number for every model parameter, or a list of one per parameter"
GAIN = "a number > 0, a list of them (a diagonal) or a symmetric positive definite matrix, one row per model parameter"

SECTIONS: tuple[Section, ...] = (
    Section("", True, "The top level: the run's name, length and noise seed, and the sections below."),
    Section("robot", True, "The simulated arm: a closed-form arm of the papers or any URDF tree."),
    Section("plant", False, "Effects on the simulated arm only (the controller's model does not know them), and what integrates it."),
    Section("plant.payload", False, "A change of the true parameters at `time` (a payload picked up)."),
    Section("plant.disturbance", False, "A bounded torque disturbance `d_i(t) = constant_i + amplitude_i sin(2 pi frequency_i t + phase_i)` from `start` to `end`."),
    Section("model", False, "The controller's model of the arm: which parameters it adapts and their initial values."),
    Section("controller", True, "The control law and its gains (`e = q - q_d`, `s = e' + Lambda e`)."),
    Section("adaptation", False, "The adaptation law of an adaptive controller and its gains (absent: no adaptation)."),
    Section("adaptation.robust", False, "Robust modifications of the adaptation law: leakage, projection, dead zone."),
    Section("observer", False, "Where the controller's velocity comes from."),
    Section("sensor", False, "The position sensor (sampled mode only)."),
    Section("actuator", False, "Torque limits."),
    Section("trajectory", True, "The desired motion `q_d(t)`."),
    Section("sampling", False, "How the controller runs (continuous or sampled) and how the plant is integrated."),
    Section("initial", False, "The initial state."),
    Section("output", False, "What is logged and how the metrics are taken."),
)

FIELDS: tuple[Field, ...] = (
    # top level
    Field("", "name", "a string", "A name for the run (file names of `adaptarm run`).", "`\"\"`", "", "panda_tracking"),
    Field("", "description", "a string", "Free text.", "`\"\"`", "", "what this case shows"),
    Field("", "duration", "a finite number > 0 (s)", "Length of the run. **Required.**", example=0.02),
    Field("", "seed", "an integer >= 0", "Seed of the sensor noise.", "0", 0, 3),
    Field("", "robot", "a table", "See [robot].", example={"kind": "pt01"}),
    Field("", "plant", "a table", "See [plant].", example={"viscous": 0.1}),
    Field("", "model", "a table", "See [model].", example={"parameter_scale": 1.2}),
    Field("", "controller", "a table", "See [controller].", example={"kind": "slotine_li", "lambda": 5.0, "kd": 2.0}),
    Field("", "adaptation", "a table", "See [adaptation].", example={"kind": "gradient", "gamma": 0.1}),
    Field("", "observer", "a table", "See [observer].", example={"kind": "none"}),
    Field("", "sensor", "a table", "See [sensor].", example={"noise_std": 1e-5}),
    Field("", "actuator", "a table", "See [actuator].", example={"saturation": 100.0}),
    Field("", "trajectory", "a table", "See [trajectory].", example={"kind": "sinusoid", "amplitude": 0.2, "frequency": 0.5}),
    Field("", "sampling", "a table", "See [sampling].", example={"mode": "sampled", "period": 0.002}),
    Field("", "initial", "a table", "See [initial].", example={"qd": 0.0}),
    Field("", "output", "a table", "See [output].", example={"decimation": 2}),
    # robot
    Field("robot", "kind", "", "Which robot. **Required.**", example="urdf"),
    Field("robot", "urdf", "a path (relative to the scenario file, or absolute)", "The URDF file (kind `\"urdf\"`).", example="arm.urdf"),
    Field("robot", "fixed_joints", "a list of joint names of the URDF", "Joints locked at `fixed_positions` (e.g. a gripper's fingers).", "none", example=["wrist_roll"]),
    Field("robot", "fixed_positions", "one number for every fixed joint, or one per fixed joint (rad or m)", "Where the fixed joints are locked.", "0", example=[0.3], needs={"robot.fixed_joints": ["wrist_roll"]}),
    Field("robot", "parameters", "a list of numbers: the arm's standard parameters (4 for kco89, 3 for pt01)", "The closed-form arm's true parameters.", "the paper's",
          example=[0.2, 0.1, 0.5, 1.0]),
    Field("robot", "gravity", "3 numbers (m/s^2)", "Overrides the gravity vector.", "`[0, 0, -9.81]`", example=[0.0, 0.0, -9.8]),
    Field("robot", "inertia_check", '`"physical"` (positive semidefinite and the triangle inequality) or `"semidefinite"`', "How the URDF's link inertias are checked.",
          "`\"physical\"`", "physical", "semidefinite"),
    # plant
    Field("plant", "engine", "", "What integrates the arm (`adaptarm run --plant` overrides it).", "`\"adaptarm\"`", "adaptarm", "adaptarm"),
    Field("plant", "mujoco_integrator", "", "MuJoCo's integrator, with `engine = \"mujoco\"` (MuJoCo's `opt.integrator`).", "`\"rk4\"` with MuJoCo", "rk4",
          example="euler", needs={"plant.engine": "mujoco"}),
    Field("plant", "viscous", PER_JOINT + " >= 0 (N m s)", "Unmodelled viscous friction `-b q'`.", "none", example=0.1),
    Field("plant", "coulomb", PER_JOINT + " >= 0 (N m)", "Unmodelled Coulomb friction `-Fc sgn(q')` (not with MuJoCo).", "none", example=0.05),
    Field("plant", "coulomb_smoothing", "a finite number >= 0 (rad/s)", "Velocity scale of `tanh(q'/eps)` in place of the sign; 0: the exact sign.", "0", 0.0, 0.01),
    Field("plant", "payload", "a table", "See [plant.payload].", example={"time": 0.01, "mass": 0.5}),
    Field("plant", "disturbance", "a table", "See [plant.disturbance].", example={"constant": 0.1}),
    Field("plant.payload", "time", "a finite number > 0 and < duration (s)", "When the parameters change. **Required** in the table.", example=0.01, needs={"plant.payload.mass": 0.5}),
    Field("plant.payload", "mass", "a finite number >= 0 (kg)", "URDF robots: a point mass on the last moving body.", example=0.5, needs={"plant.payload.time": 0.01}),
    Field("plant.payload", "com", "3 numbers (m)", "URDF robots: its centre of mass in the last body's frame.", "`[0, 0, 0]`", example=[0.0, 0.0, 0.05],
          needs={"plant.payload.time": 0.01, "plant.payload.mass": 0.5}),
    Field("plant.payload", "inertia", "6 numbers `[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]` (kg m^2)", "URDF robots: its inertia about its centre of mass.", "a point mass",
          example=[1e-3, 0.0, 1e-3, 0.0, 0.0, 1e-3], needs={"plant.payload.time": 0.01, "plant.payload.mass": 0.5}),
    Field("plant.payload", "parameters", "the arm's standard parameters (a list)", "Closed-form arms: the true parameters after the change.",
          example=[0.0, 0.0, 0.0], needs={"robot": {"kind": "pt01"}, "plant.payload": {"time": 0.01}}),
    Field("plant.disturbance", "constant", PER_JOINT + " (N m)", "Constant part.", "0", example=0.1),
    Field("plant.disturbance", "amplitude", PER_JOINT + " (N m)", "Amplitude of the sinusoid.", "0", example=0.5),
    Field("plant.disturbance", "frequency", PER_JOINT + " >= 0 (Hz)", "Frequency of the sinusoid.", "0", example=2.0),
    Field("plant.disturbance", "phase", PER_JOINT + " (rad)", "Phase of the sinusoid.", "0", example=0.5),
    Field("plant.disturbance", "start", "a finite number >= 0 (s)", "When it starts.", "0", 0.0, 0.005),
    Field("plant.disturbance", "end", "a finite number > start (s)", "When it ends.", "never", example=0.015),
    # model
    Field("model", "parameterisation", "", "Which parameters the controller adapts.", "`\"standard\"`", "standard", "base"),
    Field("model", "parameter_scale", "a finite number", "The model's parameters are the true ones times this (1.3: 30 % off); not with `parameters`.", "1", 1.0, 1.3),
    Field("model", "parameters", "the robot's standard parameters (a list, 10 per body)", "The model's standard parameters, given.", "the true ones times `parameter_scale`",
          example=[0.0, 0.0, 0.0], needs={"robot": {"kind": "pt01"}}),
    # controller
    Field("controller", "kind", "", "The control law. **Required.**", example="slotine_li"),
    Field("controller", "lambda", PER_JOINT + " > 0 (1/s); a single number for kco89", "`Lambda` of the sliding surface, or KCO89's filter pole.", example=5.0),
    Field("controller", "kd", PER_JOINT + " > 0 (N m s)", "`K_D`, the feedback on `s` (or a damping torque per velocity error).", example=2.0),
    Field("controller", "kv", PER_JOINT + " > 0 (1/s)", "`K_v` of `f1 = q''_d - K_v e' - K_p e`.", example=20.0),
    Field("controller", "kp", PER_JOINT + " > 0 (1/s^2)", "`K_p` of `f1 = q''_d - K_v e' - K_p e`.", example=100.0),
    Field("controller", "ki", PER_JOINT + " > 0 (1/s^3)", "Sadegh-Horowitz's integral gain.", example=10.0),
    Field("controller", "filter_start", '`"zero_output"` or `"zero_state"`', "KCO89's filter start.", "`\"zero_output\"` (kco89)", "zero_output", "zero_state"),
    Field("controller", "a", "a finite number > 0", "PT01's weight of the bounded error `e_A` in `e_T^ = (qd_hat - q'_d) + a e_A`.", example=20.0),
    Field("controller", "bounded_error", "true or false", "PT01: false replaces `e_A` by `e` (an ablation, not PT01's law).", "true (pt01)", True, False),
    # adaptation
    Field("adaptation", "kind", "", "The adaptation law (an adaptive controller's only).", "`\"none\"`", "none", "gradient"),
    Field("adaptation", "gamma", GAIN, "The gradient law's `Gamma`.", example=0.1),
    Field("adaptation", "k_i", GAIN, "The PI law's integral gain `K_I`.", example=0.1),
    Field("adaptation", "k", GAIN, "The PI law's proportional gain `K`.", example=0.01),
    Field("adaptation", "p0", GAIN, "The composite law's initial gain `P(0)`.", example=1.0),
    Field("adaptation", "omega", "a finite number > 0 (rad/s)", "The composite law's filter bandwidth.", example=10.0),
    Field("adaptation", "forgetting", "a finite number >= 0 (1/s)", "The composite law's forgetting factor.", "0", example=0.1),
    Field("adaptation", "p_min", "a finite number >= 0, <= p_max", "Lower bound on `P`'s eigenvalues (composite).", "0", example=1e-3),
    Field("adaptation", "p_max", "a finite number > 0", "Upper bound on `P`'s eigenvalues (composite).", "inf", example=100.0),
    Field("adaptation", "gain_scale", '`"absolute"` or `"relative"` (each parameter\'s gain entry times its size squared)', "How the gains are scaled.",
          "`\"absolute\"` (gradient, pi, composite)", "absolute", "relative"),
    Field("adaptation", "robust", "a table", "See [adaptation.robust].", example={"dead_zone": 0.01}),
    Field("adaptation.robust", "leakage", "", "The leakage.", "`\"none\"`", "none", "sigma", needs={"adaptation.robust.sigma": 0.1}),
    Field("adaptation.robust", "sigma", "a finite number > 0", "Fixed sigma-modification's `sigma`.", example=0.1),
    Field("adaptation.robust", "sigma0", "a finite number > 0", "Switching sigma's `sigma0`.", example=0.5),
    Field("adaptation.robust", "m0", "a finite number > 0", "Switching sigma's `M0`.", example=0.5),
    Field("adaptation.robust", "nu", "a finite number > 0", "e-modification's `nu`.", example=0.1),
    Field("adaptation.robust", "center", PER_PARAMETER, "The leakage pulls the estimates towards it.", "0", example=0.0),
    Field("adaptation.robust", "lower", PER_PARAMETER + " (<= upper)", "Projection onto `lower <= theta^ <= upper`; with `upper`.", "none",
          example=-10.0, needs={"adaptation.robust.upper": 10.0}),
    Field("adaptation.robust", "upper", PER_PARAMETER, "Projection's upper bounds; with `lower`.", "none", example=10.0, needs={"adaptation.robust.lower": -10.0}),
    Field("adaptation.robust", "dead_zone", "a finite number > 0", "No adaptation while `|v| < dead_zone`.", "none", example=0.01),
    # observer
    Field("observer", "kind", "", "Where the controller's velocity comes from.", "`\"none\"` (measured)", "none", "dirty_derivative", needs={"observer.bandwidth": 100.0}),
    Field("observer", "bandwidth", PER_JOINT + " > 0 (rad/s)", "The dirty derivative's `omega`.", example=100.0),
    Field("observer", "l1", PER_JOINT + " > 0", "PT01's observer gain `L1`.", example=100.0),
    Field("observer", "l2", PER_JOINT + " > 0", "PT01's observer gain `L2`.", example=1000.0),
    Field("observer", "initial_velocity", PER_JOINT, "PT01's initial velocity estimate `x2^(0)`.", "0 (pt01)", 0.0, 0.0),
    # sensor
    Field("sensor", "quantisation", PER_JOINT + " > 0 (rad or m)", "Encoder resolution.", "none", example=1e-4),
    Field("sensor", "noise_std", PER_JOINT + " >= 0 (rad or m)", "Seeded Gaussian position noise.", "none", example=1e-5),
    Field("sensor", "velocity_noise_std", PER_JOINT + " >= 0", "Gaussian velocity noise (measured velocity only).", "none", example=1e-3),
    Field("sensor", "delay", "an integer >= 0 (samples)", "Measurement delay.", "0", 0, 1),
    # actuator
    Field("actuator", "saturation", PER_JOINT + ' > 0 (inf: none), or `"urdf"` (the URDF\'s effort limits)', "`|tau_i| <= saturation_i`.", "none", example=50.0),
    Field("actuator", "rate_limit", PER_JOINT + " > 0 (inf: none; N m/s)", "Sampled mode: `|tau_i[k] - tau_i[k-1]| <= rate_limit_i T`.", "none", example=1e4),
    # trajectory
    Field("trajectory", "kind", "", "The desired motion. **Required.**", example="sinusoid", needs={"trajectory.amplitude": 0.1, "trajectory.frequency": 1.0}),
    Field("trajectory", "start", PER_JOINT, "Quintic: the start position.", example=0.0),
    Field("trajectory", "goal", PER_JOINT, "Quintic: the goal position.", example=0.5),
    Field("trajectory", "t0", "a finite number >= 0 (s)", "Quintic: when the move starts.", "0 (quintic)", 0.0, 0.0),
    Field("trajectory", "t1", "a finite number > t0 (s)", "Quintic: when it ends.", example=1.0),
    Field("trajectory", "times", "a list of >= 2 increasing times (s)", "Via points: their times.", example=[0.0, 1.0, 2.0]),
    Field("trajectory", "points", "one row per time, one column per joint", "Via points: the positions.", example=[[0.0, 0.0], [0.5, 0.2], [0.0, 0.4]]),
    Field("trajectory", "offset", PER_JOINT, "Sinusoid: `offset`.", "0 (sinusoid)", 0.0, 0.1),
    Field("trajectory", "amplitude", PER_JOINT, "Sinusoid: `amplitude`.", example=0.3),
    Field("trajectory", "frequency", PER_JOINT + " >= 0 (Hz)", "Sinusoid: `frequency`.", example=0.5),
    Field("trajectory", "phase", PER_JOINT + " (rad)", "Sinusoid: `phase`.", "0 (sinusoid)", 0.0, 1.5),
    Field("trajectory", "t", "a list of >= 2 increasing times (s)", "Table: the sample times.", example=[0.0, 1.0]),
    Field("trajectory", "q", "one row per time, one column per joint", "Table: the positions.", example=[[0.0, 0.0], [0.1, 0.2]]),
    Field("trajectory", "qd", "one row per time, one column per joint", "Table: the velocities (optional).", "interpolated", example=[[0.0, 0.0], [0.0, 0.0]]),
    Field("trajectory", "qdd", "one row per time, one column per joint; only with qd", "Table: the accelerations (optional).", "interpolated",
          example=[[0.0, 0.0], [0.0, 0.0]], needs={"trajectory.qd": [[0.0, 0.0], [0.0, 0.0]]}),
    Field("trajectory", "center", "2 numbers (m)", "Circle: its centre in the arm's plane.", example=[0.6, 0.2]),
    Field("trajectory", "radius", "a finite number > 0 (m)", "Circle: its radius.", example=0.15),
    Field("trajectory", "link_lengths", "2 numbers > 0 (m)", "Circle: the arm's link lengths (required unless robot.kind = \"pt01\").", "the pt01 arm's", example=[0.4, 0.4]),
    Field("trajectory", "start_angle", "a finite number (rad)", "Circle: where on it the end point starts, about the centre.", "0 (circle)", 0.0, 0.5),
    Field("trajectory", "ramp", "a finite number > 0 (s)", "Circle: time to speed up, and to slow down.", "2 (circle)", 2.0, 1.0),
    Field("trajectory", "cruise_cycles", "a finite number >= 0", "Circle: cycles at constant speed between the ramps.", "12 (circle)", 12.0, 3.0),
    Field("trajectory", "cycle_period", "a finite number > 0 (s)", "Circle: seconds per cruise cycle.", "1 (circle)", 1.0, 2.0),
    Field("trajectory", "elbow", '`"down"` (q2 > 0) or `"up"` (q2 < 0)', "Circle: the inverse kinematics' branch.", "`\"down\"` (circle)", "down", "up"),
    # sampling
    Field("sampling", "mode", "", "How the controller runs.", "`\"continuous\"`", "continuous", "sampled"),
    Field("sampling", "period", "a finite number > 0, <= duration (s)", "Integration step (continuous) or control period `T` (sampled).", "0.001", 0.001, 0.002),
    Field("sampling", "substeps", "an integer >= 1", "RK4 steps per period.", "1 (rk4)", 1, 4),
    Field("sampling", "integrator", "", "What integrates adaptarm's plant.", "`\"rk4\"`", "rk4", "dop853"),
    Field("sampling", "rtol", "a finite number > 0", "DOP853's relative tolerance.", "1e-10 (dop853)", 1e-10, 1e-8),
    Field("sampling", "atol", "a finite number > 0", "DOP853's absolute tolerance.", "1e-12 (dop853)", 1e-12, 1e-10),
    # initial
    Field("initial", "q", PER_JOINT, "`q(0)`.", "`q_d(0)`", example=0.1),
    Field("initial", "qd", PER_JOINT, "`q'(0)`.", "`q'_d(0)`", example=0.0),
    Field("initial", "theta_hat", PER_PARAMETER, "`theta^(0)`.", "the model's parameters", example=0.0),
    # output
    Field("output", "decimation", "an integer >= 1", "Log every k-th period.", "1", 1, 10),
    Field("output", "file", "a path", "Where `adaptarm run` (and `stream`) write the run (`.npz`).", "none", example="out/run.npz"),
    Field("output", "monitors", "true or false", "Passivity and Lyapunov monitors.", "true", True, False),
    Field("output", "metrics_after", "a finite number >= 0, <= duration (s)", "The \"after\" metrics start here.", "`min(0.5, duration / 4)`", example=0.01),
    Field("output", "settling_band", "a finite number > 0 (rad or m); not with settling_fraction", "The settling-time band.", "`settling_fraction` of the motion's size",
          example=1e-3),
    Field("output", "settling_fraction", "a finite number > 0; not with settling_band", "The settling band as a fraction of the motion's size (its largest joint range or initial error).",
          "0.02", 0.02, 0.05),
    Field("output", "divergence_bound", "a finite number > 0", "The run stops when `|q|` or `|q'|` exceeds it.", "1e6", 1e6, 1e3),
    Field("output", "stream", "true or false; true only with `file`", "Write the log to `file` in chunks as the run goes (bounded memory).", "false", False, True,
          needs={"output.file": "out/streamed.npz"}),
    Field("output", "keep_rows", "an integer >= 2", "With `stream`: the most rows the returned run keeps.", "100000", 100000, 1000),
)


# ---- cooperative scenarios -------------------------------------------------------------------

POSE = "a pose: planar `[x, y, angle]` (m, rad); spatial `[x, y, z, roll, pitch, yaw]`"
ALL_JOINTS = "one number for every joint of all arms, or one per joint (arm after arm)"
ARM_JOINTS = "one number for every joint of the arm, or one per joint"
TASK = "one number, or one per task coordinate (planar 3: x, y, angle; spatial 6)"
WRENCH = "one number, one per wrench component (planar 3: f_x, f_y, m_z; spatial 6) for every arm, or one per component of every arm (arm after arm)"

COOP_SECTIONS: tuple[Section, ...] = (
    Section("", True, "The top level: a file is cooperative when it has `[[arms]]`; the run's name, length, noise seed, task space and gravity."),
    Section("arms", True, "One `[[arms]]` table per arm: its model, base placement, grasp and gains. A field of an arm is `arms.<name>.<field>` "
            "(or `arms.<index>.<field>`, from 0) for `adaptarm run --set`, `adaptarm sweep --grid` and `CooperativeScenario.with_values`."),
    Section("object", True, "The carried rigid object: its true inertial parameters, the estimate's start and the object-level gains."),
    Section("object.trajectory", True, "The desired object motion."),
    Section("controller", False, "The cooperative controller."),
    Section("adaptation", False, "The adaptation laws (one per arm, one for the object) and their robust modification."),
    Section("load", False, "The load distribution (weighted pseudo-inverse of the grasp map), the squeeze and the internal-force loop."),
    Section("disturbance", False, "A bounded torque disturbance on every joint, `d(t) = constant + amplitude sin(2 pi frequency t)`."),
    Section("sensor", False, "Sensor models (sampled mode only): the joint measurements as for one arm, and force/torque sensors at the grasps whose "
            "readings the internal-force loop takes (logged as `contact_wrench_measured`; the exact wrenches stay `contact_wrench`). Seeded by `seed`."),
    Section("plant", False, "The closed chain's constraint stabilisation."),
    Section("sampling", False, "How the controller runs (continuous or sampled) and the integration step."),
    Section("output", False, "What is logged."),
)

_START = [0.6, 0.45, 0.0]

COOP_FIELDS: tuple[Field, ...] = (
    Field("", "name", "a string", "A name for the run.", "`\"cooperative\"`", "cooperative", "coop_demo"),
    Field("", "description", "a string", "Free text.", "`\"\"`", "", "two arms carry a bar"),
    Field("", "duration", "a finite number > 0 (s)", "Length of the run. **Required.**", example=0.5),
    Field("", "seed", "an integer >= 0", "Seed of the sensor noise.", "0", 0, 3),
    Field("", "space", '`"planar"` (wrenches `[f_x, f_y, m_z]`) or `"spatial"` (6)', "The task space: planar arms in the x-y plane or arms in space.", "`\"planar\"`",
          "planar", "planar"),
    Field("", "gravity", "3 numbers (m/s^2, world axes; z = 0 for a planar task)", "Gravity.", "`[0, -9.81, 0]` planar, `[0, 0, -9.81]` spatial", example=[0.0, -9.8, 0.0]),
    Field("", "arms", "a list of tables (`[[arms]]`)", "See [arms]."),
    Field("", "object", "a table", "See [object]."),
    Field("", "controller", "a table", "See [controller].", example={"kind": "za91"}),
    Field("", "adaptation", "a table", "See [adaptation].", example={"kind": "none"}),
    Field("", "load", "a table", "See [load].", example={"squeeze": 2.0}),
    Field("", "disturbance", "a table", "See [disturbance].", example={"constant": 0.1}),
    Field("", "sensor", "a table", "See [sensor].", example={"delay": 1}, needs={"sampling.mode": "sampled"}),
    Field("", "plant", "a table", "See [plant].", example={"baumgarte": 10.0}),
    Field("", "sampling", "a table", "See [sampling].", example={"period": 0.002}),
    Field("", "output", "a table", "See [output].", example={"decimation": 2}),
    # arms
    Field("arms", "name", "a string, no other arm's", "The arm's name (joints `name/joint`, parameters `name/...`).", "`arm1`, `arm2`, ...", example="left"),
    Field("arms", "kind", "", "The arm's model. **Required.**", example="planar_rods"),
    Field("arms", "lengths", "a list of numbers > 0 (m)", "The rods' lengths.", example=[0.45, 0.40, 0.15]),
    Field("arms", "masses", "a list of numbers > 0 (kg), one per rod", "The rods' masses.", example=[2.0, 1.5, 0.5]),
    Field("arms", "urdf", "a path (relative to the scenario file, or absolute)", "The arm's URDF file."),
    Field("arms", "frame", "the name of a link or fixed-joint frame of the URDF", "The grasp frame `g_i`."),
    Field("arms", "base", POSE, "The arm's base placement in the world.", "the world origin", example=[0.0, 0.0, 0.0]),
    Field("arms", "grasp", POSE, "The grasp frame in the object frame. **Required.**", example=[-0.2, 0.0, 0.0]),
    Field("arms", "posture", "one number per joint of the arm (rad or m)", "The inverse kinematics' seed (and a redundant arm's posture).", "0.1 for every joint",
          example=[1.9, -1.84, -0.06]),
    Field("arms", "kd", ARM_JOINTS + " > 0 (N m s)", "`K_i`, the feedback on the arm's `s_i`.", "5", 5.0, 6.0),
    Field("arms", "lambda", ARM_JOINTS + " > 0 (1/s)", "`Lambda_i` (reference = \"joint\").", "10", 10.0, 12.0),
    Field("arms", "estimate_scale", "a finite number > 0", "`a_i^(0)` = this times the true parameters.", "1", 1.0, 1.2),
    Field("arms", "gamma", "a finite number > 0", "`Gamma_i` of the arm's law (times the identity).", "1", 1.0, 1.5),
    Field("arms", "null_space_gain", "a finite number >= 0 (1/s)", "A redundant arm's pull towards its posture.", "0", 0.0, 0.5),
    # object
    Field("object", "mass", "a finite number > 0 (kg)", "The object's mass. **Required.**", example=1.6),
    Field("object", "com", "3 numbers (m, object frame)", "Its centre of mass.", "`[0, 0, 0]`", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    Field("object", "inertia", "3 numbers >= 0 (kg m^2)", "Principal moments about the centre of mass, object axes. **Required.**", example=[1e-9, 0.021, 0.021]),
    Field("object", "estimate_scale", "a finite number > 0", "`a_o^(0)` = this times the true parameters.", "1", 1.0, 1.2),
    Field("object", "gamma", "a finite number > 0", "`Gamma_o` of the object's law.", "1", 1.0, 1.5),
    Field("object", "lambda", TASK + " > 0 (1/s)", "`Lambda_o`: `nu_r = nu_d - Lambda_o e_o`.", "10", 10.0, 8.0),
    Field("object", "kd", TASK + " > 0", "`K_o`, the feedback on `s_o`.", "10", 10.0, [20.0, 20.0, 2.0]),
    Field("object", "trajectory", "a table", "See [object.trajectory]."),
    # object trajectory
    Field("object.trajectory", "kind", "", "The desired object motion. **Required.**", example="hold"),
    Field("object.trajectory", "start", POSE, "The object's pose at t = 0 (the arms start holding it there). **Required.**", example=_START),
    Field("object.trajectory", "radius", "a finite number >= 0 (m)", "Circle: its radius.", "0.06 (circle_tilt)", 0.06, 0.05),
    Field("object.trajectory", "period", "a finite number > 0 (s)", "Circle: the period of the circle and of the tilt.", "4 (circle_tilt)", 4.0, 5.0),
    Field("object.trajectory", "ramp", "a finite number >= 0 (s)", "Circle: the smooth start's length.", "1 (circle_tilt)", 1.0, 0.5),
    Field("object.trajectory", "tilt", "a finite number (rad)", "Circle: the tilt's amplitude.", "0 (circle_tilt)", 0.0, 0.1),
    Field("object.trajectory", "start_angle", "a finite number (rad)", "Circle: where on the circle the start is, about its centre.", "-pi/2 (circle_tilt: the centre above the start)",
          -1.5707963267948966, -1.4),
    Field("object.trajectory", "normal", "3 numbers, not all zero (world axes); z for a planar task", "Circle: the axis of its plane.", "`[0, 0, 1]` (circle_tilt)", [0.0, 0.0, 1.0],
          [0.0, 0.0, 1.0]),
    Field("object.trajectory", "tilt_axis", "3 numbers, not all zero (world axes); z for a planar task", "Circle: the tilt's axis.", "`[0, 0, 1]` (circle_tilt)", [0.0, 0.0, 1.0],
          [0.0, 0.0, 1.0]),
    Field("object.trajectory", "start_time", "a finite number >= 0 (s)", "Waypoints: when the first move starts.", "0 (waypoints)", 0.0, 0.5),
    Field("object.trajectory", "times", "a list of increasing times > start_time (s)", "Waypoints: when each pose is reached.", example=[1.0]),
    Field("object.trajectory", "poses", "one pose per time (rows)", "Waypoints: the poses.", example=[[0.6, 0.46, 0.0]]),
    # controller
    Field("controller", "kind", "", "The controller.", "`\"za91\"`", "za91", "za91"),
    Field("controller", "reference", "", "How the arms' reference velocities are made.", "`\"consistent\"` (za91)", "consistent", "joint"),
    Field("controller", "clik_gain", "a finite number > 0 (1/s)", "The closed-loop inverse kinematics' gain (reference = \"joint\").", "20 (joint)", 20.0, 25.0),
    Field("controller", "damping", "a finite number >= 0", "The damping of the arms' pseudo-inverses (0: exact).", "0 (za91)", 0.0, 0.01),
    # adaptation
    Field("adaptation", "kind", "", "The adaptation laws.", "`\"gradient\"`", "gradient", "none"),
    Field("adaptation", "robust", "", "The laws' robust modification.", "`\"none\"` (gradient)", "none", "switching_sigma",
          needs={"adaptation.sigma0": 0.5, "adaptation.m0": 2.0}),
    Field("adaptation", "sigma0", "a finite number > 0", "Switching sigma's `sigma0`.", example=0.5, needs={"adaptation.m0": 2.0}),
    Field("adaptation", "m0", "a finite number > 0", "Switching sigma's `M0` relative to each law's start: `M0 = m0 |a^(0)|`.", example=2.0, needs={"adaptation.sigma0": 0.5}),
    # load
    Field("load", "shares", "one number > 0 per arm", "The load distribution's weights (an arm with a larger share carries more).", "1 for every arm", example=[1.0, 2.0]),
    Field("load", "moment_scale", "a finite number > 0 (m)", "The length that weighs moments against forces in the distribution.", "0.2", 0.2, 0.3),
    Field("load", "squeeze", "a finite number (N)", "The internal force's set point (squeeze along the grasps' line).", "0", 0.0, 8.0),
    Field("load", "force_gain", "a finite number >= 0; > 0 only with sampling.mode = \"sampled\"", "`K_F` of the internal-force loop on the measured wrenches.", "0", 0.0, 0.5,
          needs={"sampling.mode": "sampled"}),
    Field("load", "force_integral_gain", "a finite number >= 0; > 0 only sampled", "`K_FI`, its integral gain.", "0", 0.0, 1.0, needs={"sampling.mode": "sampled"}),
    # disturbance
    Field("disturbance", "constant", ALL_JOINTS + " (N m)", "Constant part.", "0", example=0.5),
    Field("disturbance", "amplitude", ALL_JOINTS + " >= 0 (N m)", "Amplitude of the sinusoid.", "0", example=0.2),
    Field("disturbance", "frequency", ALL_JOINTS + " >= 0 (Hz)", "Frequency of the sinusoid.", "0", example=0.1),
    # sensor
    Field("sensor", "quantisation", ALL_JOINTS + " > 0 (rad or m)", "Encoder resolution.", "none", example=1e-5, needs={"sampling.mode": "sampled"}),
    Field("sensor", "noise_std", ALL_JOINTS + " >= 0 (rad or m)", "Seeded Gaussian position noise.", "none", example=1e-5, needs={"sampling.mode": "sampled"}),
    Field("sensor", "velocity_noise_std", ALL_JOINTS + " >= 0", "Seeded Gaussian velocity noise.", "none", example=1e-4, needs={"sampling.mode": "sampled"}),
    Field("sensor", "delay", "an integer >= 0 (samples)", "Delay of the joint measurements.", "0", example=1, needs={"sampling.mode": "sampled"}),
    Field("sensor", "wrench_noise_std", WRENCH + " >= 0 (N, N m)", "Seeded Gaussian noise of the force/torque sensors.", "none", example=0.1, needs={"sampling.mode": "sampled"}),
    Field("sensor", "wrench_bias", WRENCH + " (N, N m)", "Their constant bias.", "none", example=[0.1, 0.0, 0.0], needs={"sampling.mode": "sampled"}),
    Field("sensor", "wrench_bandwidth", WRENCH + " > 0 (rad/s)", "Their first-order low-pass filter (read every period with an internal-force loop, else at every logged instant).",
          "none", example=200.0, needs={"sampling.mode": "sampled"}),
    # plant, sampling, output
    Field("plant", "baumgarte", "a finite number >= 0 (1/s)", "Baumgarte's rate `alpha` of the grasp constraints.", "20", 20.0, 30.0),
    Field("sampling", "mode", "", "How the controller runs.", "`\"continuous\"`", "continuous", "sampled"),
    Field("sampling", "period", "a finite number > 0 (s)", "Integration step (continuous) or control period (sampled).", "0.001", 0.001, 0.002),
    Field("sampling", "substeps", "an integer >= 1", "RK4 steps per period.", "1", 1, 2),
    Field("output", "decimation", "an integer >= 1", "Log every k-th period.", "1", 1, 5),
    Field("output", "metrics_after", "a finite number >= 0 (s)", "The \"after\" metrics (`object_position_error_max_after`, ...) start here.", "`min(10, duration / 2)`", example=0.01),
)


def cooperative_fields(section: str) -> list[Field]:
    """The documented fields of cooperative `section` (``""`` for the top level), in order.

    Parameters
    ----------
    section : str

    Returns
    -------
    list of Field
    """
    return [f for f in COOP_FIELDS if f.section == section]


def cooperative_used_by(section: str, key: str) -> dict[str, str]:
    """The cooperative kinds of `section` that use its field `key` (kind name to ``"required"``
    or ``"optional"``), as `used_by` for one arm.

    Parameters
    ----------
    section, key : str

    Returns
    -------
    dict of str to str

    Examples
    --------
    >>> cooperative_used_by("object.trajectory", "times")
    {'waypoints': 'required'}
    """
    return _used_by(kinds.cooperative_registry(), section, key)


def _sections() -> dict[str, Section]:
    return {s.path: s for s in SECTIONS}


def section_fields(section: str) -> list[Field]:
    """The documented fields of `section` (dotted path, ``""`` for the top level), in order.

    Parameters
    ----------
    section : str

    Returns
    -------
    list of Field
    """
    return [f for f in FIELDS if f.section == section]


def kind_fields() -> dict[str, str]:
    """Every field that names a kind, as the registry lists them: dotted path to section.

    Returns
    -------
    dict of str to str
        ``{"controller.kind": "controller", "sampling.integrator": "sampling", ...}``.
    """
    return {path: path.rpartition(".")[0] for path in kinds.registry()}


def used_by(section: str, key: str) -> dict[str, str]:
    """The kinds of `section` (by the registry) that use its field `key`: kind name to
    ``"required"`` or ``"optional"``; empty for a field every kind of the section takes.

    Parameters
    ----------
    section, key : str

    Returns
    -------
    dict of str to str
    """
    return _used_by(kinds.registry(), section, key)


def _used_by(registry: dict[str, list[dict[str, Any]]], section: str, key: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for path, entries in registry.items():
        if path.rpartition(".")[0] != section:
            continue
        for entry in entries:
            if key in entry["required"]:
                out[entry["name"]] = "required"
            elif key in entry["optional"]:
                out[entry["name"]] = "optional"
    return out


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _code(value: Any) -> str:
    if isinstance(value, bool):
        return f"`{'true' if value else 'false'}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, dict):
        inner = ", ".join(f"{k} = {_code(v).strip('`')}" for k, v in value.items())
        return f"`{{{inner}}}`"
    if isinstance(value, list):
        return "`[" + ", ".join(_code(v).strip("`") for v in value) + "]`"
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value}`"


def _render(
    sections: Sequence[Section],
    fields_of: Any,
    registry: dict[str, list[dict[str, Any]]],
    used: Any,
    prefix: str,
    level: str,
) -> list[str]:
    """The Markdown of `sections`: a table of fields each, then the kinds of its kind fields."""
    kind_of_section: dict[str, list[str]] = {}
    for path in registry:
        kind_of_section.setdefault(path.rpartition(".")[0], []).append(path)
    lines: list[str] = []
    for sec in sections:
        title = f"[{sec.path}]" if sec.path else "Top level"
        anchor = prefix + (sec.path.replace(".", "") if sec.path else "top-level")
        lines += [f'<a id="{anchor}"></a>', "", f"{level} {title}", "", sec.doc + (" **Required.**" if sec.required and sec.path else ""), ""]
        has_kinds = sec.path in kind_of_section
        lines += ["| field | what it is | allowed | default | example | used by |", "|---|---|---|---|---|---|"]
        for f in fields_of(sec.path):
            allowed = f.allowed
            if f.path in registry:
                names = ", ".join(f'`"{k["name"]}"`' for k in registry[f.path])
                allowed = f"one of {names} (below)"
            users = used(sec.path, f.key)
            used_text = ", ".join(f"`{k}`" + (" (required)" if how == "required" else "") for k, how in users.items())
            if not used_text:
                used_text = "every kind" if has_kinds and f.path not in registry else "-"
            default = _cell(f.default) if f.default else "-"
            shown = _code(f.example) if f.has_example else "-"
            lines.append(f"| `{f.key}` | {_cell(f.doc)} | {_cell(allowed)} | {default} | {shown} | {used_text} |")
        lines.append("")
        for path in kind_of_section.get(sec.path, []):
            key = path.rpartition(".")[2]
            extra = path == "controller.kind" and prefix == ""
            lines += [f"{level}# `{key}`", ""]
            if extra:
                lines += ["| kind | adaptive | requires | accepts | what it is |", "|---|---|---|---|---|"]
            else:
                lines += ["| kind | requires | accepts | what it is |", "|---|---|---|---|"]
            for k in registry[path]:
                req = ", ".join(f"`{x}`" for x in k["required"]) or "-"
                opt = ", ".join(f"`{x}`" for x in k["optional"]) or "-"
                adaptive = (" yes |" if k.get("adaptive") else " no |") if extra else ""
                lines.append(f'| `"{k["name"]}"` |{adaptive} {req} | {opt} | {_cell(k["summary"])} |')
            lines.append("")
    return lines


def cooperative_format() -> str:
    """The cooperative part of the reference (`scenario_format` ends with it).

    Returns
    -------
    str
    """
    text = scenario_format()
    return text[text.index('<a id="cooperative-scenarios"></a>') :]


def scenario_format() -> str:
    """The reference of the scenario format as Markdown: every section and field, its default
    and allowed values, and every kind with the fields it requires and accepts (from the
    registry of kinds).

    Returns
    -------
    str
    """
    lines = [
        "# The scenario format",
        "",
        "<!-- Generated by `python -m adaptarm.docs --write docs/scenario-format.md` from the registry of kinds",
        "(crates/sim/src/registry.rs, `adaptarm.kinds.registry()`) and the field table of python/adaptarm/docs.py.",
        "Do not edit: tests/test_scenario_docs.py fails when this file differs from what the generator writes. -->",
        "",
        "A scenario is one TOML file (or the same structure as nested dicts, `adaptarm.Scenario.from_dict`) that",
        "describes a whole simulation. Validation collects every mistake at once (`ScenarioError.mistakes`: the",
        "field's dotted path, what was given and what is allowed), refuses unknown fields and fields the chosen",
        "kind does not use, and fills in every default, so `Scenario.to_toml()` writes them back. A per-joint",
        "field takes one number for every joint or one per joint; a gain of the adaptation law takes a number,",
        "a list (a diagonal) or a matrix. `adaptarm scenario --template URDF` prints a commented starting file for",
        "an arm, and the files in `scenarios/` and `examples/` are complete cases. Several arms carrying one",
        "object have a format of their own: [cooperative scenarios](#cooperative-scenarios).",
        "",
        "Sections: " + ", ".join(f"[{s.path}](#{s.path.replace('.', '')})" if s.path else "[top level](#top-level)" for s in SECTIONS) + ".",
        "",
    ]
    lines += _render(SECTIONS, section_fields, kinds.registry(), used_by, "", "##")
    lines += [
        '<a id="cooperative-scenarios"></a>',
        "",
        "# Cooperative scenarios",
        "",
        "A file with `[[arms]]` describes several arms rigidly holding one object (Zribi & Ahmad 1991; `adaptarm.CooperativeScenario`,",
        "`adaptarm.simulate`, `adaptarm run`, `adaptarm sweep`). Validation collects every mistake at once as for one arm, and",
        "fills in the defaults below (`CooperativeScenario.get` and `to_dict` show them). Its kinds are",
        "`adaptarm.kinds.cooperative_registry()` (`adaptarm kinds --cooperative`). A field of an arm is `arms.<name>.<field>`",
        "(or `arms.<index>.<field>`): `adaptarm run FILE --set arms.arm1.kd=12 --set load.squeeze=10`.",
        "",
        "Sections: " + ", ".join(f"[{s.path}](#coop-{s.path.replace('.', '')})" if s.path else "[top level](#coop-top-level)" for s in COOP_SECTIONS) + ".",
        "",
    ]
    lines += _render(COOP_SECTIONS, cooperative_fields, kinds.cooperative_registry(), cooperative_used_by, "coop-", "##")
    return "\n".join(lines).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m adaptarm.docs [--write FILE | --check FILE]``; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional

    Returns
    -------
    int
        0, or 1 when ``--check`` finds the file different (or missing).
    """
    p = argparse.ArgumentParser(prog="python -m adaptarm.docs", description="The scenario format's reference (docs/scenario-format.md), generated.")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--write", metavar="FILE", default=None, help="write it to FILE")
    g.add_argument("--check", metavar="FILE", default=None, help="exit 1 when FILE differs from it")
    args = p.parse_args(argv)
    text = scenario_format()
    if args.write:
        Path(args.write).parent.mkdir(parents=True, exist_ok=True)
        Path(args.write).write_text(text)
        return 0
    if args.check:
        path = Path(args.check)
        if not path.exists() or path.read_text() != text:
            print(f"{path} is not what `python -m adaptarm.docs` generates: run python -m adaptarm.docs --write {path}", file=sys.stderr)
            return 1
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
