"""Parameters of the orbit controller (:class:`OrbitParams`), with units, bounds and defaults.

Each field of :class:`OrbitParams` is declared once, with :func:`carote.schema.param`:
its kind, unit, valid range, one-sentence meaning and, where needed, a longer note. That
declaration is the only description of a parameter. :meth:`OrbitParams.__post_init__`
validates against it, :func:`carote.teleop.orbit_params_from_mapping` reads files with it, the
class docstring's ``Attributes`` section is generated from it, and so is the parameter table of
``docs/orbit_controller.md`` (:func:`parameter_table`; a test checks that the page is current).

Checks that need the robot (one acceleration limit per arm joint, locked joints and the
shoulder frame that exist, a planar base for base alignment) are made by
:class:`carote.teleop.OrbitController`.
"""

from __future__ import annotations

from dataclasses import dataclass

from carote.schema import (
    NON_NEGATIVE,
    POSITIVE,
    Bounds,
    Kind,
    check_fields,
    document_fields,
    markdown_table,
    nested,
    param,
    parameters,
)
from carote.teleop.commands import OrbitLimits

__all__ = ["OrbitParams", "numeric_fields", "parameter_table"]


@document_fields
@dataclass(frozen=True)
class OrbitParams:
    """Parameters of :class:`OrbitController` (SI units).

    Every field is declared with its unit, valid range and meaning; the ``Attributes`` section
    below is generated from those declarations (see :mod:`carote.teleop.params`).
    """

    axis_length_m: float = param(
        0.1,
        Kind.NUMBER,
        "Distance ``L`` behind the end effector of the second point that, with the end effector, "
        "defines the sagittal line (the RCM line of eq. 3.2).",
        unit="m",
        bounds=POSITIVE,
    )
    position_gain: float = param(
        2.0, Kind.NUMBER, "Gain on the tip-position error.", unit="1/s", bounds=POSITIVE
    )
    rcm_gain: float = param(8.0, Kind.NUMBER, "Gain on the RCM error.", unit="1/s", bounds=POSITIVE)
    gain_threshold_m: float = param(
        0.0,
        Kind.NUMBER,
        "Below this error the gains decay linearly to ``gain_floor`` of their value; 0 keeps "
        "them constant.",
        unit="m",
        bounds=NON_NEGATIVE,
        notes="This is the variable gain K(e) the thesis uses against oscillation under delay.",
    )
    gain_floor: float = param(
        0.3,
        Kind.NUMBER,
        "Fraction of the gain kept at zero error when ``gain_threshold_m > 0``.",
        bounds=Bounds(0.0, 1.0, low_inclusive=False),
    )
    convergence_law: str = param(
        "proportional",
        Kind.STRING,
        "How the tip and RCM errors are driven to zero: `proportional` (eq. 3.4, with ``K(e)`` "
        "when ``gain_threshold_m > 0``) or `sliding-mode`, which adds a term of constant "
        "magnitude ``sliding_speed_mps`` along each error, smoothed inside ``boundary_layer_m``.",
        choices=("proportional", "sliding-mode"),
        notes="Sliding mode: ``dx = K(e) e + V sat(|e| / phi) e / |e|``. Outside the boundary "
        "layer the error shrinks by at least ``V`` per second, so it reaches the layer in finite "
        "time; inside, the law is linear with gain ``K + V / phi`` and continuous, so it does "
        "not chatter.",
    )
    sliding_speed_mps: float = param(
        0.05,
        Kind.NUMBER,
        "``V``: the sliding-mode term's magnitude outside the boundary layer.",
        unit="m/s",
        bounds=POSITIVE,
    )
    boundary_layer_m: float = param(
        0.01,
        Kind.NUMBER,
        "``phi``: error below which the sliding-mode term is linear (a saturated sign).",
        unit="m",
        bounds=POSITIVE,
    )
    manipulability_gain: float = param(
        0.5, Kind.NUMBER, "``eta_m`` of the manipulability self-motion.", bounds=NON_NEGATIVE
    )
    joint_limit_gain: float = param(
        0.0,
        Kind.NUMBER,
        "Gain of the self-motion away from the arm's joint limits; 0 disables it.",
        bounds=NON_NEGATIVE,
        notes="The self-motion is the gradient of ``-sum ((q - q_mid) / (q_max - q_min))^2``.",
    )
    radius_gain: float = param(
        2.0,
        Kind.NUMBER,
        "``eta_rho`` of the line-parameter self-motion.",
        unit="1/s",
        bounds=NON_NEGATIVE,
    )
    acceleration_limits: tuple[float, ...] | None = param(
        None,
        Kind.NUMBERS,
        "Arm joint acceleration bounds for the velocity box, one per arm joint; none: no braking.",
        unit="rad/s^2",
        bounds=POSITIVE,
        optional=True,
        notes="They bound the speed toward a position limit by the braking speed "
        "``sqrt(2 a (q_max - q))``, so a joint slows down before its limit instead of running "
        "into it at full speed.",
    )
    limit_velocity_change: bool = param(
        False,
        Kind.BOOLEAN,
        "Also bound each command's change per period by ``a dt`` (a box around the previous "
        "command).",
        notes="Off by default: with greedy SNS this box moves with the previous solution and "
        "the active set can alternate from one period to the next (a two-period limit cycle, "
        "seen on the youBot's arm yaw during transverse orbits).",
    )
    locked_joints: tuple[str, ...] = param(
        (),
        Kind.JOINT_NAMES,
        "Arm joints that never move (e.g. the wrist roll, not actuated in the thesis).",
    )
    collision_influence_m: float = param(
        0.15,
        Kind.NUMBER,
        "Influence distance ``d0`` of the repulsive field.",
        unit="m",
        bounds=POSITIVE,
    )
    collision_gain: float = param(
        0.0005,
        Kind.NUMBER,
        "Gain ``k`` of the repulsive field, which asks for a separation speed "
        "``k / d^2 (1/d - 1/d0)`` [m/s].",
        unit="m^4/s",
        bounds=NON_NEGATIVE,
        notes="The default asks 0.1 m/s at 11 cm with ``d0 = 0.15`` m. Much larger gains demand "
        "metres per second, take all the freedom the orbit task needs, and push the camera off "
        "the target.",
    )
    collision_band_m: float = param(
        0.05,
        Kind.NUMBER,
        "Width ``delta`` of a band just outside ``d0`` where a link may approach an obstacle at "
        "most at ``collision_approach_speed * (d - d0) / delta``; 0 disables the band.",
        unit="m",
        bounds=NON_NEGATIVE,
        notes="This velocity damper makes the allowed approach speed fall continuously to zero "
        "at ``d0``, where the repulsive field takes over, so a pair's row never switches on "
        "abruptly: without the band a link reaches ``d0`` at full speed, is stopped there in "
        "one period, and a motion the obstacle held back turns into a lurch when the row drops "
        "out.",
    )
    collision_approach_speed: float = param(
        0.2,
        Kind.NUMBER,
        "``xi``: the approach speed allowed at the band's outer edge.",
        unit="m/s",
        bounds=NON_NEGATIVE,
    )
    command_timeout_s: float = param(
        0.5, Kind.NUMBER, "Commands older than this stop the robot.", unit="s", bounds=POSITIVE
    )
    # nested() returns a dataclasses.field with a default factory: no instance is shared.
    limits: OrbitLimits = nested(OrbitLimits, "Bounds on operator commands.")  # noqa: RUF009
    clamp_commands: bool = param(
        False,
        Kind.BOOLEAN,
        "Clamp operator commands outside ``limits`` to them instead of rejecting them.",
    )
    base_alignment_gain: float = param(
        0.0,
        Kind.NUMBER,
        "Gain of the secondary task that turns the base's sagittal (x) axis toward the end "
        "effector's horizontal position; 0 disables it.",
        unit="1/s",
        bounds=NON_NEGATIVE,
        notes="The arm then works in front of the base. Needs a planar base (holonomic or "
        "unicycle).",
    )
    command_weights: tuple[float, float, float] = param(
        (1.0, 1.0, 1.0),
        Kind.NUMBERS,
        "Weights ``(arm joints, base linear, base angular)`` of the weighted least-norm "
        "inversion (eq. 2.20): a heavier group moves less.",
        bounds=POSITIVE,
        length=3,
        notes="The controller minimizes ``u^T W u`` in the freedom the tasks leave; the "
        "self-motion gradients follow the same metric (``W^-1`` times the gradient).",
    )
    self_collision_threshold_m: float = param(
        0.0,
        Kind.NUMBER,
        "Distance between the end effector and the shoulder below which a repulsive "
        "self-motion pushes them apart; 0 disables it.",
        unit="m",
        bounds=NON_NEGATIVE,
        notes="The self-motion is eq. 2.69 on that distance. Sweeping the threshold "
        "reconfigures the arm without moving the camera (fig. 3.10).",
    )
    self_collision_gain: float = param(
        0.05, Kind.NUMBER, "Gain ``k`` of that repulsive self-motion.", bounds=NON_NEGATIVE
    )
    shoulder_frame: str = param(
        "arm_link_2", Kind.STRING, "The frame whose origin stands for the shoulder."
    )
    split_task: bool = param(
        False,
        Kind.BOOLEAN,
        "Split the orbit task into its components in the end effector's sagittal plane, solved "
        "first, and those along the plane's normal (section 3.2.4, for a planar arm such as the "
        "youBot's).",
        notes="The sagittal plane is the vertical plane through the end effector's z axis: 4 "
        "rows, the arm's shoulder, elbow and wrist pitch with the base's forward motion; the "
        "normal has 2 rows, the arm's yaw with the base's sideways motion and turn. Each task is "
        "scaled on its own by SNS, and the manipulability self-motion maximizes the "
        "sagittal-plane ``w`` (of the two position rows in that plane). Where both tasks are "
        "met, the orbit task is met exactly as without the split. When the z axis is vertical "
        "the plane is undefined and the step falls back to the unsplit task.",
    )
    rcm_first: bool = param(
        False,
        Kind.BOOLEAN,
        "Solve the orbit task's three RCM rows (the camera's axis through the target) as a "
        "level above its three tip-position rows; with ``split_task`` the split then only "
        "sets the sagittal-plane manipulability.",
        notes="Where every row can be met this changes nothing; where the arm runs out of "
        "freedom (joints at their limits, the edge of the reach) SNS then gives up the tip's "
        "position before the camera's pointing. Off (the default): the thesis's single level "
        "per plane (eqs. 3.3-3.4), whose scaling moves both together. On battery 2026 it "
        "lowers the median RCM RMS (46 -> 33 mm) and the median chatter (0.057 -> 0.048) but "
        "leaves more unreachable runs moving at the end (90 of 159 against 63 of 165) and "
        "fewer runs within the bar (23 against 29): see docs/orbit_battery.md, session 16.",
    )
    level_gain: float = param(
        0.0,
        Kind.NUMBER,
        "Gain of the secondary task that keeps the camera level (the end effector's "
        "``level_axis`` horizontal); 0 disables it.",
        unit="1/s",
        bounds=NON_NEGATIVE,
        notes="The other lateral axis (the camera's up vector) then stays in the plane of the "
        "sagittal axis and the world up axis (section 3.2.1). With the wrist roll locked, as on "
        "the thesis's youBot, the arm keeps the camera level by its structure and the task has "
        "nothing to do.",
    )
    level_axis: str = param(
        "y", Kind.STRING, "The end-effector axis kept horizontal.", choices=("x", "y")
    )
    singularity_threshold: float = param(
        0.02,
        Kind.NUMBER,
        "Smallest singular value of an orbit task's Jacobian below which damped least squares "
        "switches on for that task; 0 disables it.",
        bounds=NON_NEGATIVE,
        notes="The singular values are over the commands that move, in the metric of "
        "``command_weights``; the damping is eq. 2.21 with the adaptive damping of "
        ":func:`carote.redundancy.adaptive_damping`. Away from singularities the task is met "
        "exactly; inside the region, bounded velocities at the price of a small task residual.",
    )
    max_damping: float = param(
        0.02,
        Kind.NUMBER,
        "``mu_max`` of that damping, reached at a singular value of zero.",
        bounds=NON_NEGATIVE,
    )
    scale_motion_weight: float = param(
        100.0,
        Kind.NUMBER,
        "``c``: the motion a whole unit of a scaled SNS level's scale is worth; where a level "
        "is scaled below 1, each scale may give up ``Delta s`` for a motion smaller by about "
        "``c Delta s``; 0 keeps the greedy SNS solution.",
        unit="rad/s",
        bounds=NON_NEGATIVE,
        notes="The greedy SNS maximizes each level's scale. On a level almost singular on the "
        "joints it leaves free (the sagittal orbit level once a joint brakes at its position "
        "limit, nearly parallel collision rows), the last percent of a small scale can cost a "
        "full-speed motion whose sign flips from period to period (issue 13's chatter at scale "
        "near 0). The trade (:meth:`carote.teleop.stack_solver.StackSolver.trade_scale`) "
        "minimizes ``|y - y_ref|^2 + c^2 sum (s_k - s_k*)^2`` with every level's residual kept "
        "and no scale above the SNS one; with ``c = 100`` a 1 % scale is worth 1 rad/s, so a "
        "well-conditioned scaled level loses well under 0.1 % of its scale. Runs only in "
        "periods where some level is scaled; elsewhere the SNS solution is kept bit for bit. "
        "See docs/orbit_battery.md, 'Chatter under task scaling'.",
    )
    scale_continuity_weight: float = param(
        16.0,
        Kind.NUMBER,
        "``lambda``: where the trade of scale for motion runs, the weight of the distance to "
        "the last period's solution against the distance to the null-space reference; 0 "
        "ignores the last period.",
        bounds=NON_NEGATIVE,
        notes="The trade's cost becomes ``|y - y_ref|^2 + lambda |y - y_prev|^2 + c^2 sum "
        "(s_k - s_k*)^2``. Where a scaled level's SNS scale jumps between periods (the greedy "
        "saturation picks another set of joints, or leaves a level at scale 0), the trade then "
        "stays near the last command within what the levels above still ask, instead of "
        "jumping with it. Issue 13: two thirds of the battery's chatter periods have a level "
        "scaled. With collision rows in the stack the term applies only where SNS met the "
        "collision level whole, whose scale the trade then keeps (no push apart is traded for "
        "smoothness); where SNS scaled it the term is off. See docs/orbit_battery.md.",
    )
    collision_release_rate: float = param(
        0.02,
        Kind.NUMBER,
        "A collision row that was active in the last period stays active until the solution "
        "without it separates its pair faster than the row asks by at least this rate; 0 "
        "releases it as soon as it is met.",
        unit="m/s",
        bounds=NON_NEGATIVE,
        notes="Hysteresis on the collision active set (issue 13, section 3): a row joins the "
        "stack where the solution violates it (by more than 1e-9 m/s) and, once active, is "
        "released only past this margin, so that a row does not flip in and out while the "
        "solution without it meets it only just. Where it is held, the pair separates at the "
        "rate the row asks, at most this much slower than it would without the row. "
        "See docs/orbit_battery.md, 'Branch switching'.",
    )
    clearance_gain: float = param(
        0.0,
        Kind.NUMBER,
        "Gain ``k`` of the clearance self-motion: the repulsive field of eq. 2.69 on every "
        "link-obstacle distance below ``clearance_influence_m``, added to the manipulability "
        "self-motion; 0 disables it.",
        unit="m^4/s",
        bounds=NON_NEGATIVE,
        notes="With it the self-motion follows a linear combination of the manipulability and "
        "the clearance potentials (chapter 1), weighted by ``manipulability_gain`` and this "
        "gain. Off by default: the contact-aware controller (``carote.aware``) switches it on "
        "once a contact is mapped. Needs link shapes (the collision task's).",
    )
    clearance_influence_m: float = param(
        0.08,
        Kind.NUMBER,
        "Influence distance ``d0`` of the clearance self-motion.",
        unit="m",
        bounds=POSITIVE,
    )
    clearance_max_speed_fraction: float = param(
        0.25,
        Kind.NUMBER,
        "The clearance self-motion is scaled down so that no command exceeds this fraction of "
        "its velocity limit (a bounded field action).",
        bounds=POSITIVE,
    )

    def __post_init__(self) -> None:
        """Check every field against its declaration.

        Raises:
            ConfigurationError: a field of the wrong kind or out of range; the message names
                ``OrbitParams.<field>``, the value and the valid range.
        """
        check_fields(self)


def numeric_fields() -> tuple[str, ...]:
    """Names of the scalar number fields of :class:`OrbitParams`, in declaration order.

    These are the parameters an experiment's ``[sweep]`` can vary.
    """
    return tuple(name for name, spec in parameters(OrbitParams) if spec.kind is Kind.NUMBER)


def parameter_table() -> str:
    """The markdown table of every :class:`OrbitParams` field (``limits.*`` rows inline).

    Columns: name, type, unit, default, valid range, meaning. ``docs/orbit_controller.md``
    holds this table; ``tests/test_params_schema.py`` checks that it is current.
    """
    return markdown_table(OrbitParams)
