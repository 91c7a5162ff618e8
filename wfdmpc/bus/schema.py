"""Bus message types and THE table of their wire layouts and bounds (schema version 1).

Every message is a fixed header plus float64 arrays (the codec is in :mod:`wfdmpc.bus.codec`).
Array 0 always holds the kind's scalar fields in table order; the named arrays follow.
:func:`schema_table` prints the whole layout from :data:`SPECS`, which is the one authority; run
``python -m wfdmpc.bus.schema`` to see it.

Why a hand-made ``struct`` + numpy layout rather than msgpack: the sizes are explicit in the
header, so a receiver checks the total size and every array length before touching the data;
the float block is read with one ``np.frombuffer`` (no per-element type checks, no copies) and
checked for NaN/inf in one pass; and the layout is language-neutral and documented byte by byte.

Units are SI. Bounds are closed intervals and are deliberately wide ("physically possible"),
not operating limits: their job is to reject corrupt or nonsensical data, not to clip control.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal

import numpy as np

SCHEMA_VERSION = 2  # 2: Reference carries p_ref_now_W, Measurement ct_held

# ---- bounds shared by several fields (one place each) ------------------------------------------
TIME_BOUND_S = 1e9  # |time_s| ≤ 1e9 s (~31 years); negative allowed for spin-up clocks
STEP_MAX = 2**53  # steps are exact in float64 and int64
ITERATION_MAX = 2**31 - 1
POWER_MAX_W = 1e9  # one turbine
FARM_POWER_MAX_W = 1e11  # a whole farm (reference signals)
THRUST_MAX_N = 1e8
CT_MAX = 10.0  # C'_T (disk-based thrust coefficient) of any sane turbine is far below
WIND_MAX_MS = 100.0
ITERATE_MAX = 1e20  # ADMM internals (duals, targets, residual parts): finite and sane only
RHO_MIN, RHO_MAX = 1e-30, 1e30
MAX_EXTRAS = 256  # length of AdmmIterate.extras


class Kind(enum.IntEnum):
    """Message kind codes on the wire (byte 6 of the header). Never renumber; only append."""

    MEASUREMENT = 1
    SETPOINT = 2
    REFERENCE = 3
    STEP_DATA = 4
    ADMM_ITERATE = 5
    ADMM_BROADCAST = 6
    VERIFICATION = 7
    CONTROL = 8
    ADMM_DONE = 9
    FAULT_EVENT = 10
    HOST_ITERATES = 11
    HOST_MEASUREMENTS = 12
    HOST_SETPOINTS = 13
    HOST_STEP_DATA = 14


class Command(enum.IntEnum):
    """Lifecycle commands carried by :class:`Control`."""

    START = 1  # launcher/operator on ``control``: deployment configured, the plant may start
    STEP = 2  # plant on ``plant/step``: step ``step`` begins
    STOP = 3  # on ``control``: abort the run (launcher/operator); on ``plant/end``: it is over
    # 4 was READY (a role ready for a step): nothing needed it; never reuse the code


# ---- message types (immutable; arrays are read-only float64 views after decoding) -------------
@dataclass(frozen=True, eq=False)
class Measurement:
    """Plant → agent i: what turbine i measured at the end of step ``step``.

    ``ct_command`` is the C'_T the turbine is commanded now (its converter's reading of the power
    setpoint, the filter's input); ``ct_held`` is the last command the plant admitted for it,
    the base of the rate limit the plant checks the next setpoint against (an agent whose
    setpoint was not applied — dropped mid-step, clamped — resynchronises on it)."""

    KIND: ClassVar[Kind] = Kind.MEASUREMENT
    step: int
    time_s: float
    turbine: int
    power_W: float
    thrust_N: float
    ct_applied: float
    ct_command: float
    U_disk_mps: float
    ct_held: float


@dataclass(frozen=True, eq=False)
class Setpoint:
    """Agent i (or a central controller) → plant: the command for step ``step``."""

    KIND: ClassVar[Kind] = Kind.SETPOINT
    step: int
    time_s: float
    turbine: int
    power_setpoint_W: float
    ct_command: float


@dataclass(frozen=True, eq=False)
class Reference:
    """Reference role → aggregator/plant: the farm power reference over the horizon.

    ``p_ref_W`` (M,) is what control plans against (P_ref(t + k·h), k = 1..M, or P_ref(t) held,
    by the scenario's preview); ``p_ref_now_W``, ``p_cmd_W``, ``f_Hz`` and ``dfdt_Hz_per_s`` are
    the frequency block's values at the step's own time t (the plant records them beside the
    power it made at t)."""

    KIND: ClassVar[Kind] = Kind.REFERENCE
    step: int
    time_s: float
    p_ref_W: np.ndarray  # (M,) P_ref(k), k = 1..M
    p_cmd_W: float
    f_Hz: float
    dfdt_Hz_per_s: float
    p_ref_now_W: float


@dataclass(frozen=True, eq=False)
class StepData:
    """Agent i → aggregator: the QP data the agent used at step ``step`` (for verification)."""

    KIND: ClassVar[Kind] = Kind.STEP_DATA
    step: int
    time_s: float
    turbine: int
    U_mps: float
    ct_filtered: float
    ct_prev: float


@dataclass(frozen=True, eq=False)
class AdmmIterate:
    """Agent i → aggregator: the local ADMM iterate of iteration ``iteration``."""

    KIND: ClassVar[Kind] = Kind.ADMM_ITERATE
    step: int
    iteration: int
    time_s: float
    turbine: int
    power_W: np.ndarray  # (M,) P_i(k)
    mean_force_N: np.ndarray  # (M,) the agent's copy m_i of the mean force
    ct: np.ndarray  # (M,) commanded C'_T c_i(k), k = 0..M-1
    extras: np.ndarray  # (0..MAX_EXTRAS,) algorithm-defined scalars (e.g. residual parts)


@dataclass(frozen=True, eq=False)
class HostIterates:
    """Agent host → aggregator: the ADMM iterates of K of its agents for one iteration, in one
    message (one put, one decode instead of K). ``turbine`` carries the host's id; agent j of
    the batch is turbine ``turbines[j]``, its arrays are rows j of the (K, M) blocks, and its
    extras are the next ``extras_len[j]`` values of ``extras`` (the AdmmIterate layout)."""

    KIND: ClassVar[Kind] = Kind.HOST_ITERATES
    step: int
    iteration: int
    time_s: float
    turbine: int  # the host id
    turbines: np.ndarray  # (K,) 0-based turbine ids, as floats on the wire
    power_W: np.ndarray  # (K·M,) row-major
    mean_force_N: np.ndarray  # (K·M,)
    ct: np.ndarray  # (K·M,)
    extras_len: np.ndarray  # (K,)
    extras: np.ndarray  # (Σ extras_len,)


_COLUMNS: dict[type, tuple[str, ...]] = {}  # RowBlock kind -> its column names (derived once)


@dataclass(frozen=True, eq=False)
class RowBlock:
    """Per-turbine messages of one step for an agent host's K turbines, as one message (one put,
    one decode instead of K, and they arrive together). ``turbine`` carries the host's id; row
    j is turbine ``turbines[j]``'s message of kind ``ROW``, its fields the j-th entries of the
    columns after the header fields (:meth:`columns`: the row kind's scalars, in order). The
    receiving endpoint hands the rows on one by one, so a role reads them as if each had come
    on its own key."""

    ROW: ClassVar[type]
    step: int
    time_s: float
    turbine: int  # the host id
    turbines: np.ndarray  # (K,) 0-based turbine ids, as floats on the wire

    @classmethod
    def columns(cls) -> tuple[str, ...]:
        """The names of the per-row columns: the fields a kind adds to the header's."""
        return _COLUMNS.setdefault(cls, tuple(f.name for f in fields(cls)[len(fields(RowBlock)):]))

    def rows(self) -> list[Any]:
        """The K per-turbine messages; ValueError if the columns do not fit together."""
        turbines = self.turbines.tolist()
        cols = [getattr(self, name).tolist() for name in self.columns()]
        if any(len(c) != len(turbines) for c in cols):
            raise ValueError(f"{type(self).__name__} of host {self.turbine}: columns of lengths "
                             f"{[len(turbines), *map(len, cols)]} (allowed: all equal)")
        if any(t != int(t) for t in turbines) or len(set(turbines)) != len(turbines):
            raise ValueError(f"{type(self).__name__} of host {self.turbine}: turbine ids must "
                             "be distinct integers")
        return [self.ROW(self.step, self.time_s, int(t), *values)
                for t, *values in zip(turbines, *cols, strict=True)]

    @classmethod
    def of(cls, host: int, rows: list[Any]) -> Any:
        """One message of ``rows`` (messages of kind ``ROW`` of one step) for host ``host``."""
        step, time_s = rows[0].step, rows[0].time_s
        if any(m.step != step or m.time_s != time_s for m in rows):
            raise ValueError(f"{cls.__name__}.of: rows of different steps")
        col = lambda name: np.array([getattr(m, name) for m in rows], dtype=float)  # noqa: E731
        return cls(step, time_s, host, col("turbine"), *(col(name) for name in cls.columns()))


@dataclass(frozen=True, eq=False)
class HostMeasurements(RowBlock):
    """Plant → agent host h: its turbines' :class:`Measurement` of step ``step``."""

    KIND: ClassVar[Kind] = Kind.HOST_MEASUREMENTS
    ROW: ClassVar[type] = Measurement
    power_W: np.ndarray  # (K,) each a Measurement field
    thrust_N: np.ndarray
    ct_applied: np.ndarray
    ct_command: np.ndarray
    U_disk_mps: np.ndarray
    ct_held: np.ndarray


@dataclass(frozen=True, eq=False)
class HostSetpoints(RowBlock):
    """Agent host h → plant: its agents' :class:`Setpoint` of step ``step``."""

    KIND: ClassVar[Kind] = Kind.HOST_SETPOINTS
    ROW: ClassVar[type] = Setpoint
    power_setpoint_W: np.ndarray  # (K,) each a Setpoint field
    ct_command: np.ndarray


@dataclass(frozen=True, eq=False)
class HostStepData(RowBlock):
    """Agent host h → aggregator: its agents' :class:`StepData` of step ``step``."""

    KIND: ClassVar[Kind] = Kind.HOST_STEP_DATA
    ROW: ClassVar[type] = StepData
    U_mps: np.ndarray  # (K,) each a StepData field
    ct_filtered: np.ndarray
    ct_prev: np.ndarray


@dataclass(frozen=True, eq=False)
class AdmmBroadcast:
    """Aggregator → agents: what every agent needs for the next local solve (O(M) numbers).

    ``price`` (M,): the sharing step's marginal cost of farm power; ``mean_force_N`` (M,): the
    consensus mean thrust m(k); ``mix`` (0..MAX_EXTRAS,): acceleration coefficients (empty for a
    plain step); ``restart``: agents drop their acceleration memory first; ``done``: stop and
    apply the commands of iteration ``select_iteration``.
    """

    KIND: ClassVar[Kind] = Kind.ADMM_BROADCAST
    step: int
    iteration: int
    time_s: float
    done: bool
    restart: bool
    select_iteration: int
    price: np.ndarray
    mean_force_N: np.ndarray
    mix: np.ndarray


@dataclass(frozen=True, eq=False)
class Verification:
    """Aggregator → recorder: distributed vs centralized answer at step ``step``."""

    KIND: ClassVar[Kind] = Kind.VERIFICATION
    step: int
    iteration: int  # ADMM iterations used
    time_s: float
    converged: bool
    primal_residual: float
    dual_residual: float
    max_ct_gap: float
    rel_objective_gap: float
    admm_wall_s: float
    central_wall_s: float


@dataclass(frozen=True, eq=False)
class Control:
    """Lifecycle: START/abort from the launcher or an operator, STEP and the end of the run
    from the plant (which command may travel on which key:
    :data:`wfdmpc.bus.topics.CONTROL_COMMANDS`)."""

    KIND: ClassVar[Kind] = Kind.CONTROL
    step: int
    time_s: float
    command: Command
    turbine: int = -1  # −1: not from/for a turbine


@dataclass(frozen=True, eq=False)
class AdmmDone:
    """Aggregator → plant: step ``step`` is decided; ``live`` lists the turbines (0-based ids, as
    floats on the wire) whose agents took part and owe the plant a setpoint. ``iteration`` is
    the number of ADMM iterations; ``status`` a ``SolveStatus`` code (see STATUS_CODES)."""

    KIND: ClassVar[Kind] = Kind.ADMM_DONE
    step: int
    iteration: int
    time_s: float
    status: int
    live: np.ndarray


@dataclass(frozen=True, eq=False)
class FaultEvent:
    """Launcher → monitors: a fault was injected into turbine ``turbine``'s agent at step
    ``step``; ``fault`` is a code of FAULT_CODES, ``duration_s`` the planned freeze (else 0)."""

    KIND: ClassVar[Kind] = Kind.FAULT_EVENT
    step: int
    time_s: float
    turbine: int
    fault: int
    duration_s: float


# Fault kinds in the order of their codes on the wire (FaultEvent.fault); "thaw" is the end of a
# freeze (SIGCONT).
FAULT_CODES: tuple[str, ...] = ("kill", "freeze", "thaw", "restart")

# SolveStatus values in the order of their codes on the wire (AdmmDone.status).
STATUS_CODES: tuple[str, ...] = ("optimal", "optimal_inaccurate", "max_iterations", "time_limit",
                                 "infeasible", "error")
MAX_TURBINES = 100_000
MAX_BATCH = 4096  # agents in one HostIterates
BATCH_HORIZON = 64  # longest horizon a HostIterates batch is sized for

Message = (Measurement | Setpoint | Reference | StepData | AdmmIterate | AdmmBroadcast
           | Verification | Control | AdmmDone | FaultEvent | HostIterates | HostMeasurements
           | HostSetpoints | HostStepData)


# ---- the table -------------------------------------------------------------------------------
Convert = Literal["float", "int", "bool", "command"]


@dataclass(frozen=True)
class ScalarSpec:
    """A scalar field stored in array 0: closed bounds [lo, hi] in ``unit``."""

    name: str
    lo: float
    hi: float
    unit: str = ""
    convert: Convert = "float"


@dataclass(frozen=True)
class ArraySpec:
    """A float64 array field; ``length`` is ``"M"`` (the horizon) or an inclusive range."""

    name: str
    lo: float
    hi: float
    unit: str = ""
    length: Literal["M"] | tuple[int, int] = "M"


@dataclass(frozen=True)
class KindSpec:
    """Layout of one kind. ``turbine``: required (0..N-1), none (−1) or optional (either)."""

    cls: type
    turbine: Literal["required", "none", "optional"]
    iteration: bool  # header iteration meaningful (else it must be 0)
    scalars: tuple[ScalarSpec, ...]
    arrays: tuple[ArraySpec, ...] = ()


_CT = (0.0, CT_MAX)
_MEASURED = (
    ScalarSpec("power_W", 0.0, POWER_MAX_W, "W"),
    ScalarSpec("thrust_N", 0.0, THRUST_MAX_N, "N"),
    ScalarSpec("ct_applied", *_CT),
    ScalarSpec("ct_command", *_CT),
    ScalarSpec("U_disk_mps", 0.0, WIND_MAX_MS, "m/s"),
    ScalarSpec("ct_held", *_CT),
)
_COMMANDED = (
    ScalarSpec("power_setpoint_W", 0.0, POWER_MAX_W, "W"),
    ScalarSpec("ct_command", *_CT),
)
_STEPPED = (
    ScalarSpec("U_mps", 0.0, WIND_MAX_MS, "m/s"),
    ScalarSpec("ct_filtered", *_CT),
    ScalarSpec("ct_prev", *_CT),
)


def _rows_spec(cls: type, row: tuple[ScalarSpec, ...]) -> KindSpec:
    """A :class:`RowBlock` kind: the turbine ids, then one column per scalar of the row kind,
    each with that scalar's bounds."""
    return KindSpec(cls, "required", False, (), arrays=(
        ArraySpec("turbines", 0.0, MAX_TURBINES - 1, "", (1, MAX_BATCH)),
        *(ArraySpec(f.name, f.lo, f.hi, f.unit, (1, MAX_BATCH)) for f in row)))


SPECS: dict[Kind, KindSpec] = {
    Kind.MEASUREMENT: KindSpec(Measurement, "required", False, _MEASURED),
    Kind.SETPOINT: KindSpec(Setpoint, "required", False, _COMMANDED),
    # The frequency block's raw output is sent as is (it may dip below 0 in an extreme event);
    # the QP, not the bus, decides what to do with it.
    Kind.REFERENCE: KindSpec(Reference, "none", False, (
        ScalarSpec("p_cmd_W", -FARM_POWER_MAX_W, FARM_POWER_MAX_W, "W"),
        ScalarSpec("f_Hz", 0.0, 100.0, "Hz"),
        ScalarSpec("dfdt_Hz_per_s", -100.0, 100.0, "Hz/s"),
        ScalarSpec("p_ref_now_W", -FARM_POWER_MAX_W, FARM_POWER_MAX_W, "W"),
    ), arrays=(ArraySpec("p_ref_W", -FARM_POWER_MAX_W, FARM_POWER_MAX_W, "W"),)),
    Kind.STEP_DATA: KindSpec(StepData, "required", False, _STEPPED),
    # Iterates are solver outputs: a solver tolerance may put them a hair outside physical
    # bounds, so power and force only need to be sane, C'_T within the physical box.
    Kind.ADMM_ITERATE: KindSpec(AdmmIterate, "required", True, (), arrays=(
        ArraySpec("power_W", -POWER_MAX_W, POWER_MAX_W, "W"),
        ArraySpec("mean_force_N", -THRUST_MAX_N * 10, THRUST_MAX_N * 10, "N"),
        ArraySpec("ct", -CT_MAX, CT_MAX),
        ArraySpec("extras", -ITERATE_MAX, ITERATE_MAX, "", (0, MAX_EXTRAS)),
    )),
    Kind.HOST_ITERATES: KindSpec(HostIterates, "required", True, (), arrays=(
        ArraySpec("turbines", 0.0, MAX_TURBINES - 1, "", (1, MAX_BATCH)),
        ArraySpec("power_W", -POWER_MAX_W, POWER_MAX_W, "W", (1, MAX_BATCH * BATCH_HORIZON)),
        ArraySpec("mean_force_N", -THRUST_MAX_N * 10, THRUST_MAX_N * 10, "N",
                  (1, MAX_BATCH * BATCH_HORIZON)),
        ArraySpec("ct", -CT_MAX, CT_MAX, "", (1, MAX_BATCH * BATCH_HORIZON)),
        ArraySpec("extras_len", 0.0, MAX_EXTRAS, "", (1, MAX_BATCH)),
        ArraySpec("extras", -ITERATE_MAX, ITERATE_MAX, "", (0, MAX_BATCH * MAX_EXTRAS)),
    )),
    Kind.HOST_MEASUREMENTS: _rows_spec(HostMeasurements, _MEASURED),
    Kind.HOST_SETPOINTS: _rows_spec(HostSetpoints, _COMMANDED),
    Kind.HOST_STEP_DATA: _rows_spec(HostStepData, _STEPPED),
    Kind.ADMM_BROADCAST: KindSpec(AdmmBroadcast, "none", True, (
        ScalarSpec("done", 0.0, 1.0, "", "bool"),
        ScalarSpec("restart", 0.0, 1.0, "", "bool"),
        ScalarSpec("select_iteration", -2, ITERATION_MAX, "", "int"),  # −2: re-open the step
    ), arrays=(
        ArraySpec("price", -ITERATE_MAX, ITERATE_MAX),
        ArraySpec("mean_force_N", -THRUST_MAX_N * 10, THRUST_MAX_N * 10, "N"),
        ArraySpec("mix", -ITERATE_MAX, ITERATE_MAX, "", (0, MAX_EXTRAS)),
    )),
    Kind.VERIFICATION: KindSpec(Verification, "none", True, (
        ScalarSpec("converged", 0.0, 1.0, "", "bool"),
        ScalarSpec("primal_residual", 0.0, ITERATE_MAX),
        ScalarSpec("dual_residual", 0.0, ITERATE_MAX),
        ScalarSpec("max_ct_gap", 0.0, 2 * CT_MAX),
        ScalarSpec("rel_objective_gap", -1e6, 1e6),
        ScalarSpec("admm_wall_s", 0.0, 1e6, "s"),
        ScalarSpec("central_wall_s", 0.0, 1e6, "s"),
    )),
    Kind.ADMM_DONE: KindSpec(AdmmDone, "none", True, (
        ScalarSpec("status", 0, len(STATUS_CODES) - 1, "", "int"),
    ), arrays=(ArraySpec("live", 0.0, MAX_TURBINES - 1, "", (0, MAX_TURBINES)),)),
    Kind.CONTROL: KindSpec(Control, "optional", False, (
        ScalarSpec("command", min(Command), max(Command), "", "command"),
    )),
    Kind.FAULT_EVENT: KindSpec(FaultEvent, "required", False, (
        ScalarSpec("fault", 0, len(FAULT_CODES) - 1, "", "int"),
        ScalarSpec("duration_s", 0.0, 1e6, "s"),
    )),
}
KIND_OF_CLASS: dict[type, Kind] = {spec.cls: kind for kind, spec in SPECS.items()}
for _spec in SPECS.values():  # a row block's columns are its row kind's scalars, in order
    if issubclass(_spec.cls, RowBlock) and _spec.cls.columns() != tuple(
            s.name for s in SPECS[KIND_OF_CLASS[_spec.cls.ROW]].scalars):
        raise RuntimeError(f"{_spec.cls.__name__}'s columns are not {_spec.cls.ROW.__name__}'s "
                           "fields")


def schema_table() -> str:
    """The wire layout of every kind, generated from :data:`SPECS` (one line per field)."""
    lines = [f"wfdmpc bus schema v{SCHEMA_VERSION}",
             "header (little-endian, 34 bytes): magic 'WFDM' | u16 version | u8 kind | u8 flags=0"
             " | i32 turbine | i64 step | i32 iteration | f64 time_s | u16 n_arrays;"
             " then u32 length per array; then the float64 arrays back to back",
             f"all kinds: step in [0, {STEP_MAX}], |time_s| ≤ {TIME_BOUND_S:g} s, every float"
             " finite", ""]
    for kind, spec in SPECS.items():
        turb = {"required": "turbine 0..N-1", "none": "turbine −1",
                "optional": "turbine −1 or 0..N-1"}[spec.turbine]
        it = f"iteration 0..{ITERATION_MAX}" if spec.iteration else "iteration 0"
        lines.append(f"{kind.value} {kind.name} ({spec.cls.__name__}): {turb}, {it}")
        names = ", ".join(s.name for s in spec.scalars) or "(empty)"
        lines.append(f"    array 0 (length {len(spec.scalars)}): {names}")
        for s in spec.scalars:
            lines.append(f"        {s.name:18s} [{s.lo:g}, {s.hi:g}] {s.unit} ({s.convert})")
        for i, a in enumerate(spec.arrays, start=1):
            length = "M" if a.length == "M" else f"{a.length[0]}..{a.length[1]}"
            lines.append(f"    array {i} {a.name:18s} length {length:7s} "
                         f"[{a.lo:g}, {a.hi:g}] {a.unit}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(schema_table())
