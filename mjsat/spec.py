"""What a run is: one frozen, validated, JSON-serializable :class:`RunSpec`.

A RunSpec names the plant and its parameters, the controller with a typed
config (:class:`PDConfig`, :class:`LyapunovConfig`, :class:`DeePCConfig`),
DeePC's data (:class:`DataSpec`), the scenario, the reference, the duration,
the impulse and the seed.  Its :attr:`RunSpec.key` is a content hash: the
same spec gives the same key on every machine and Python run, and a spec
that differs in any field gives another.

Presets are named config values (:func:`preset_config`): ``as_written`` is
the paper read literally, ``reproduce`` the documented departures of
docs/REPRODUCTION.md.  Build specs with :func:`make_spec` from flat fields
(as the CLI and sweep files give them); every unknown field is rejected,
naming it and listing the valid ones.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from typing import Any, ClassVar

from mjsat import plugins
from mjsat.errors import (
    ParameterError,
    check_choice,
    check_number,
    check_pair,
    check_whole,
    choice_error,
    shown,
)
from mjsat.params import Params, field_names

#: Version of the hashed payload; bump it when a field's meaning changes.
SCHEMA = 1

PLANTS = ("fe", "mujoco")
CONTROLLERS = ("none", "pd", "lyapunov", "deepc")
SCENARIOS = ("nominal", "uncertainty", "noise", "saturation", "sensor_noise")
#: The scenarios of the paper's Table I (the default rows of ``mjsat table``).
PAPER_SCENARIOS = SCENARIOS[:3]
PRESETS = ("as_written", "reproduce")
DEFAULT_PRESET = "reproduce"
DATA_SOURCES = ("own", "nominal")
#: How a data collection or pulse response is computed: ``fast`` (what the
#: plant offers: the FE affine map, MuJoCo's held steps) or ``step`` (the
#: driver, one control period at a time; the reference).
COLLECTION_METHODS = ("fast", "step")

CURVATURE_SOURCES = ("sensor", "hub_balance", "difference", "none")
ERROR_DEFINITIONS = ("hub", "tip")
RANK_CHOICES = ("full", "turning", "none")
SOLVER_CHOICES = ("auto", "osqp", "linear")
START_CHOICES = ("paper", "rest")

#: Longest run in control steps (the beam points alone take 0.5 GB there).
MAX_STEPS = 1_000_000
#: Largest |reference| [rad]: a tip angle beyond it is the closed loop's divergence limit.
MAX_REFERENCE = 1e3
#: Largest |impulse| [N·m] (1e9 N·m over 0.05 s spins the paper's craft at 4e4 rad/s).
MAX_IMPULSE = 1e9
#: Largest spec file read [B] (a run spec is about 1 kB; ``/dev/zero`` must not fill memory).
MAX_SPEC_BYTES = 2**20
#: Deepest nesting of a spec file's JSON (a run spec nests 3 deep).
MAX_SPEC_DEPTH = 32


def unknown_fields(what: str, given: Mapping[str, Any], valid: tuple[str, ...]) -> None:
    """A ParameterError naming the first key of ``given`` not in ``valid``
    and listing the valid ones (the one message for every unknown field)."""
    for name in given:
        if name not in valid:
            raise choice_error(f"{what} field", name, valid)


class _Config:
    """Shared behaviour of the frozen spec dataclasses: strict from_dict,
    plain-JSON to_dict."""

    KIND: ClassVar[str] = ""
    # Every subclass is a dataclass: declared so that the dataclasses
    # functions accept ``self`` and ``cls`` here.
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types only (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]):
        """The config from :meth:`to_dict` output; unknown fields raise."""
        if not isinstance(data, Mapping):
            raise ParameterError(f"{cls.KIND} must be a table of fields, not {shown(data)}")
        unknown_fields(cls.KIND, data, tuple(f.name for f in dataclasses.fields(cls)))
        return cls(**data)

    def replace(self, **changes: Any):
        """A copy with ``changes`` (validated); unknown fields raise."""
        unknown_fields(self.KIND, changes, tuple(f.name for f in dataclasses.fields(self)))
        return dataclasses.replace(self, **changes)


# -- controller configs --------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class NoneConfig(_Config):
    """No control: zero torque."""

    KIND: ClassVar[str] = "none config"


@dataclasses.dataclass(frozen=True)
class PDConfig(_Config):
    """τ = −kp (θ − θ_d) − kd θ_t (mjsat.control.pd).

    Attributes:
        kp: Proportional gain [N·m/rad], > 0.
        kd: Derivative gain [N·m·s/rad], > 0.
        output: Angle fed back: ``hub`` (collocated) or ``tip``.
    """

    KIND: ClassVar[str] = "pd config"
    kp: float = 20.0
    kd: float = 200.0
    output: str = "hub"

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = check_number(f"PD {name}", getattr(self, name), positive=True)
            object.__setattr__(self, name, value)
        check_choice("PD output", self.output, ERROR_DEFINITIONS)


@dataclasses.dataclass(frozen=True)
class LyapunovConfig(_Config):
    """The paper's boundary law (mjsat.control.lyapunov); gains of Sec. IV-B.

    Attributes:
        a1: Gain a1 (> 0; SI units, see LyapunovGains), as are the others.
        a2: Gain a2.
        k1: Gain k1.
        k2: Gain k2.
        curvature: Source of y_xx(0), y_xxt(0): ``sensor``,
            ``hub_balance``, ``difference`` or ``none``.
        error: ``hub`` (e = θ − θ_d, the paper's) or ``tip``.
    """

    KIND: ClassVar[str] = "lyapunov config"
    a1: float = 0.0428
    a2: float = 3000.0
    k1: float = 0.1
    k2: float = 2.1e-10
    curvature: str = "sensor"
    error: str = "hub"

    def __post_init__(self) -> None:
        for name in ("a1", "a2", "k1", "k2"):
            value = check_number(f"Lyapunov gain {name}", getattr(self, name), positive=True)
            object.__setattr__(self, name, value)
        check_choice("curvature source", self.curvature, CURVATURE_SOURCES)
        check_choice("error definition", self.error, ERROR_DEFINITIONS)


@dataclasses.dataclass(frozen=True)
class DeePCConfig(_Config):
    """Regularized, SVD-reduced DeePC (mjsat.control.deepc); Sec. IV-C.

    Attributes:
        t_ini: T_ini [samples].
        horizon: N [samples].
        q: Output weight of the cost [-].
        r: Input weight of the cost [-].
        lambda_g: Regularization weight on g [-].
        lambda_y: Regularization weight on σ_y [-].
        rank: ``full``, ``turning``, ``none`` (no SVD) or an integer r.
        sample_period: DeePC's sampling period [s] (a whole multiple of the
            control period) or ``auto`` (N samples span the first mode's
            period, measured from a pulse response).
        start: ``paper`` (Algorithm 1: zero torque for T_ini samples) or
            ``rest`` (the system was at rest before t = 0).
        solver: ``auto`` (the exact KKT map; OSQP only when its plan
            breaks the torque bounds), ``osqp`` (OSQP at every step) or
            ``linear`` (the exact map, no bounds).
        torque_bounds: Optional (min, max) [N·m] on the planned inputs.
    """

    KIND: ClassVar[str] = "deepc config"
    t_ini: int = 20
    horizon: int = 20
    q: float = 1000.0
    r: float = 0.25e-3
    lambda_g: float = 1000.0
    lambda_y: float = 3e5
    rank: str | int = "full"
    sample_period: float | str = 0.05
    start: str = "paper"
    solver: str = "auto"
    torque_bounds: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("t_ini", "horizon"):
            set_(self, name, check_whole(f"DeePC {name}", getattr(self, name), 1))
        for name in ("q", "r", "lambda_g", "lambda_y"):
            value = check_number(f"DeePC weight {name}", getattr(self, name), nonnegative=True)
            set_(self, name, value)
        if isinstance(self.rank, str):
            if self.rank not in RANK_CHOICES:
                raise choice_error("DeePC rank", self.rank, RANK_CHOICES + ("an integer r",))
        else:
            set_(self, "rank", check_whole("DeePC rank", self.rank, 1))
        if self.sample_period != "auto":
            set_(
                self,
                "sample_period",
                check_number("DeePC sample_period", self.sample_period, positive=True),
            )
        check_choice("DeePC start", self.start, START_CHOICES)
        check_choice("DeePC solver", self.solver, SOLVER_CHOICES)
        if self.torque_bounds is not None:
            set_(self, "torque_bounds", check_pair("DeePC torque_bounds", self.torque_bounds, True))
            if self.solver == "linear":
                raise ParameterError(
                    "DeePC solver='linear' solves the problem without inequalities; "
                    f"torque_bounds={list(self.torque_bounds)!r} need 'auto' or 'osqp'"
                )


CONFIGS: dict[str, type[_Config]] = {
    "none": NoneConfig,
    "pd": PDConfig,
    "lyapunov": LyapunovConfig,
    "deepc": DeePCConfig,
}

#: Each preset's departures from the configs' defaults (the paper's values).
_PRESET_VALUES: dict[str, dict[str, dict[str, Any]]] = {
    "as_written": {
        "lyapunov": {"curvature": "sensor"},
        "deepc": {"sample_period": 0.05, "start": "paper", "rank": "full"},
    },
    "reproduce": {
        # The printed law diverges under a 0.05 s hold and, run continuously,
        # settles in > 400 s; without its root-strain terms it gives the
        # paper's 58.6 s (docs/REPRODUCTION.md, "Lyapunov").
        "lyapunov": {"curvature": "none"},
        # N = 20 samples span one period of the first flexible mode, measured
        # from a pulse response (0.55 s on the paper's plant); the system is at
        # rest before t = 0 (docs/REPRODUCTION.md).
        "deepc": {"sample_period": "auto", "start": "rest", "rank": "full"},
    },
}


def preset_config(controller: str, preset: str = DEFAULT_PRESET) -> _Config:
    """A fresh config of ``controller`` under ``preset``."""
    check_choice("controller", controller, CONTROLLERS)
    check_choice("preset", preset, PRESETS)
    return CONFIGS[controller](**_PRESET_VALUES[preset].get(controller, {}))


def controller_config(controller: str, preset: str = DEFAULT_PRESET, table: Any = None) -> Any:
    """The config of any controller (mjsat's own or a plug-in,
    :mod:`mjsat.plugins`): ``table`` (fields, validated by the controller's
    config dataclass) over its defaults -- the preset's for the four
    controllers of the paper, the dataclass's for the others."""
    plugin = plugins.resolve(controller)
    check_choice("preset", preset, PRESETS)
    if controller in CONFIGS:
        base = preset_config(controller, preset).to_dict()
        return CONFIGS[controller].from_dict({**base, **dict(table or {})})
    return plugins.make_config(plugin, table)


# -- DeePC's data ----------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class DataSpec(_Config):
    """How DeePC's offline data are collected (mjsat.collection, mjsat.datapolicy).

    Attributes:
        samples: Number of samples T [-].
        dither: Std of the white dither added to the PD torque [N·m].
        angles: Range of the random setpoints [rad].
        dwell: Range of the time each setpoint is held [s].
        kp: Proportional gain of the collection PD law [N·m/rad].
        kd: Derivative gain of the collection PD law [N·m·s/rad].
        source: ``own`` (on the plant DeePC controls, in the scenario's
            environment) or ``nominal`` (on the nominal plant, no noise).
        pulse_duration: Length of the pulse response behind
            ``sample_period="auto"`` [s].
    """

    KIND: ClassVar[str] = "data"
    samples: int = 4000
    dither: float = 0.5
    angles: tuple[float, float] = (-0.1, 0.2)
    dwell: tuple[float, float] = (15.0, 45.0)
    kp: float = PDConfig.kp
    kd: float = PDConfig.kd
    source: str = "own"
    pulse_duration: float = 300.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "samples", check_whole("data samples", self.samples, 2))
        set_(self, "dither", check_number("data dither", self.dither, nonnegative=True))
        set_(self, "angles", check_pair("data angles", self.angles))
        set_(self, "dwell", check_pair("data dwell", self.dwell))
        if self.dwell[0] <= 0:
            raise ParameterError(f"data dwell={list(self.dwell)!r} must be > 0 (seconds)")
        for name in ("kp", "kd", "pulse_duration"):
            set_(self, name, check_number(f"data {name}", getattr(self, name), positive=True))
        check_choice("data source", self.source, DATA_SOURCES)

    @property
    def key(self) -> str:
        """Content hash of the data spec alone."""
        return content_key({"data": self.to_dict()})


# -- the run -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class RunSpec(_Config):
    """One closed-loop run.

    Attributes:
        plant: ``fe`` or ``mujoco``.
        controller: ``none``, ``pd``, ``lyapunov``, ``deepc``, ``lqg``,
            ``mpc``, ``spc``, a name registered under the entry-point group
            ``mjsat.controllers`` or ``package.module:factory``
            (:mod:`mjsat.plugins`).
        config: The controller's typed config (its type matches
            ``controller``: the plug-in's config dataclass).
        data: DeePC's data (ignored by the other controllers, but part of
            the key only for DeePC).
        scenario: ``nominal``, ``uncertainty``, ``noise``, ``saturation`` or
            ``sensor_noise`` (:data:`SCENARIOS`; mjsat.scenarios).
        params: The nominal parameters; the plant's follow from the
            scenario.
        reference: Tip-angle reference [rad].
        duration: Length of the run [s].
        impulse: Hub torque [N·m] during the first control period (an
            unmeasured disturbance).
        seed: Seed of everything random in the run (>= 0).
        preset: The preset the config was built from (a label: the config
            holds the values).
        torque_limit: The actuator's limit U [N·m] (> 0), or None: the
            scenario's (±0.5 N·m for ``saturation``, else unlimited).  The
            plant saturates its torque at ±U (the impulse, a disturbance,
            is not limited) and the controllers are told (DeePC's input
            bounds unless its config sets its own, a clip on the Lyapunov
            and PD laws).  Hashed into :attr:`key` only when set.
    """

    KIND: ClassVar[str] = "run spec"
    plant: str = "fe"
    controller: str = "none"
    config: Any = None
    data: DataSpec = dataclasses.field(default_factory=DataSpec)
    scenario: str = "nominal"
    params: Params = dataclasses.field(default_factory=Params)
    reference: float = 0.1
    duration: float = 150.0
    impulse: float = 0.0
    seed: int = 0
    preset: str = DEFAULT_PRESET
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        check_choice("plant", self.plant, PLANTS)
        check_choice("scenario", self.scenario, SCENARIOS)
        check_choice("preset", self.preset, PRESETS)
        kind = plugins.resolve(self.controller).config_type
        if self.config is None:
            set_(self, "config", controller_config(self.controller, self.preset))
        elif isinstance(self.config, Mapping):
            set_(self, "config", plugins.make_config(plugins.resolve(self.controller), self.config))
        elif type(self.config) is not kind:
            raise ParameterError(
                f"config {shown(self.config)} is not a {kind.__name__} "
                f"(controller {self.controller!r})"
            )
        if isinstance(self.data, Mapping):
            set_(self, "data", DataSpec.from_dict(self.data))
        elif not isinstance(self.data, DataSpec):
            raise ParameterError(f"data {shown(self.data)} must be a DataSpec or a table of fields")
        if isinstance(self.params, Mapping):
            set_(self, "params", Params.from_dict(self.params))
        elif not isinstance(self.params, Params):
            raise ParameterError(f"params {shown(self.params)} must be a Params or a table")
        set_(self, "reference", check_number("reference", self.reference))
        set_(self, "impulse", check_number("impulse", self.impulse))
        bounds = (("reference", MAX_REFERENCE, "rad"), ("impulse", MAX_IMPULSE, "N·m"))
        for name, limit, unit in bounds:
            if abs(getattr(self, name)) > limit:
                raise ParameterError(
                    f"{name}={getattr(self, name)!r} is outside its accepted range "
                    f"[{-limit:g}, {limit:g}] {unit}"
                )
        set_(self, "duration", check_number("duration", self.duration, positive=True))
        set_(self, "seed", check_whole("seed", self.seed, 0))
        if self.torque_limit is not None:
            set_(
                self, "torque_limit", check_number("torque_limit", self.torque_limit, positive=True)
            )
        steps_for(self.duration, self.params.control_dt)

    @property
    def steps(self) -> int:
        """Control steps of the run (>= 1)."""
        return steps_for(self.duration, self.params.control_dt)

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain JSON (config, data and params as tables)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["config"] = plugins.config_dict(self.config)
        out["data"] = self.data.to_dict()
        out["params"] = self.params.to_dict()
        return json.loads(json.dumps(out))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec from :meth:`to_dict` output; unknown fields raise."""
        if not isinstance(data, Mapping):
            raise ParameterError(f"a run spec must be a table of fields, not {shown(data)}")
        unknown_fields(cls.KIND, data, tuple(f.name for f in dataclasses.fields(cls)))
        return cls(**data)

    def to_json(self) -> str:
        """The spec as one line of canonical JSON."""
        return canonical_json(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> RunSpec:
        """The spec from :meth:`to_json` (or any JSON object of its fields)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ParameterError(f"run spec is not valid JSON: {exc}") from None
        return cls.from_dict(data)

    @property
    def key(self) -> str:
        """The spec's content hash (16 hex digits).  The data spec is
        hashed only for controllers that collect data (DeePC, SPC, and any
        plug-in that does not declare otherwise); ``torque_limit`` only
        when set (so the keys of unlimited runs stay as they were); a
        plug-in's identity (import path, distribution, version, and the
        versions of what its config names:
        :meth:`mjsat.plugins.Plugin.identity_of`) unless it is mjsat's own."""
        payload = self.to_dict()
        plugin = plugins.resolve(self.controller)
        if not plugin.uses_data:
            payload.pop("data")
        if not plugin.builtin:
            payload["plugin"] = plugin.identity_of(self.config)
        if payload["torque_limit"] is None:
            payload.pop("torque_limit")
        return content_key(payload)

    def describe(self) -> dict[str, Any]:
        """The fields that differ from a default spec of the same
        controller and preset (config and params flattened), for display."""
        base = RunSpec(controller=self.controller, preset=self.preset).to_dict()
        mine = self.to_dict()
        out = {
            k: v for k, v in mine.items() if k not in ("config", "data", "params") and v != base[k]
        }
        for table in ("config", "data", "params"):
            out.update({f"{table}.{k}": v for k, v in mine[table].items() if v != base[table][k]})
        return out


def steps_for(duration: float, control_dt: float) -> int:
    """Number of control steps in ``duration`` [s] (>= 1); a ParameterError
    unless ``duration`` is finite, positive and at most MAX_STEPS steps."""
    check_number("duration", duration, positive=True, unit="seconds")
    steps = max(1, int(round(duration / control_dt)))
    if steps > MAX_STEPS:
        raise ParameterError(
            f"duration={duration!r} s is {steps} control steps; at most {MAX_STEPS} are allowed"
        )
    return steps


def canonical_json(data: Any) -> str:
    """JSON with sorted keys, no spaces and no NaN: the hashed form."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def content_key(payload: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of ``payload`` and the schema version,
    as 16 hex digits."""
    text = canonical_json({"schema": SCHEMA, **payload})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


#: Fields of make_spec besides RunSpec's own: parameters by name.
PARAM_FIELDS = field_names()


def make_spec(base: RunSpec | None = None, /, **fields: Any) -> RunSpec:
    """A RunSpec from flat fields, as the CLI and sweep files give them.

    ``fields`` are RunSpec fields, parameter names (``EI=80`` sets
    ``params.EI``), ``config`` / ``data`` as tables of overrides (or whole
    objects), and dotted names ``config.NAME`` / ``data.NAME`` /
    ``params.NAME`` for single overrides.  A new ``controller`` or
    ``preset`` starts from that preset's config.  ``base`` (positional, so
    that no field fills it; default: the default spec) supplies every
    field not given.
    """
    base = base or RunSpec()
    own = tuple(f.name for f in dataclasses.fields(RunSpec))
    tables: dict[str, dict[str, Any]] = {"config": {}, "data": {}, "params": {}}
    top: dict[str, Any] = {}
    for name, value in fields.items():
        head, dot, tail = name.partition(".")
        if dot and head in tables:
            tables[head][tail] = value
        elif name in tables and isinstance(value, Mapping):
            tables[name].update(value)
        elif name in PARAM_FIELDS:
            tables["params"][name] = value
        elif name in own:
            top[name] = value
        else:
            raise choice_error("run spec field", name, own + PARAM_FIELDS)
    controller = top.get("controller", base.controller)
    preset = top.get("preset", base.preset)
    if "config" in top:
        config = top.pop("config")
    elif (controller, preset) != (base.controller, base.preset):
        config = controller_config(controller, preset)
    else:
        config = base.config
    if tables["config"]:
        config = controller_config(controller, preset, {**_as_dict(config), **tables["config"]})
    data = top.pop("data", base.data)
    if tables["data"]:
        data = DataSpec.from_dict({**_as_dict(data), **tables["data"]})
    params = top.pop("params", base.params)
    if tables["params"]:
        params = Params.from_dict({**_as_dict(params), **tables["params"]})
    merged = {
        **{f: getattr(base, f) for f in own},
        **top,
        "config": config,
        "data": data,
        "params": params,
    }
    return RunSpec(**merged)


def _as_dict(value: Any) -> dict[str, Any]:
    """A config, data spec or Params (or a table) as a plain dict."""
    if isinstance(value, Mapping):
        return dict(value)
    return plugins.config_dict(value)


# -- spec files ----------------------------------------------------------------------
def read_spec_file(path: str, what: str = "--spec") -> dict[str, Any]:
    """The JSON object in the file ``path`` (a run spec, whole or in part).

    Reads at most :data:`MAX_SPEC_BYTES` and accepts at most :data:`MAX_SPEC_DEPTH` levels of
    nesting; every failure is a ParameterError naming ``what`` and the file.
    """
    where = f"{what} {shown(path)}"
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_SPEC_BYTES + 1)
    except OSError as exc:
        raise ParameterError(f"{where} cannot be read: {exc.strerror or exc}") from None
    if len(raw) > MAX_SPEC_BYTES:
        raise ParameterError(f"{where} is larger than {MAX_SPEC_BYTES} bytes: not a run spec")
    try:
        data = json.loads(raw.decode("utf-8-sig"))  # a byte-order mark is harmless
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{where} is not UTF-8 text ({exc.reason})") from None
    except RecursionError:
        raise ParameterError(f"{where} nests deeper than {MAX_SPEC_DEPTH} levels") from None
    except ValueError as exc:  # JSONDecodeError, or an integer of more than 4300 digits
        raise ParameterError(f"{where} is not valid JSON: {exc}") from None
    if _depth(data) > MAX_SPEC_DEPTH:
        raise ParameterError(f"{where} nests deeper than {MAX_SPEC_DEPTH} levels")
    if not isinstance(data, dict):
        raise ParameterError(
            f"{where} must hold a JSON object of run spec fields, not {shown(data)}"
        )
    return data


def _depth(data: Any) -> int:
    """Nesting depth of JSON ``data`` (a scalar is 0), without recursion."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        value, level = stack.pop()
        deepest = max(deepest, level)
        if level > MAX_SPEC_DEPTH:
            break
        if isinstance(value, dict):
            stack.extend((v, level + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, level + 1) for v in value)
    return deepest


def layer_specs(layers: list[Mapping[str, Any]], base: RunSpec | None = None) -> RunSpec:
    """``base`` (default: the default spec) with each layer's fields applied in turn.

    A layer is a table of RunSpec fields, whole or in part (a spec file): it overrides the
    fields it names and keeps the others, and in ``config``, ``data`` and ``params`` the
    entries it names; a new ``controller`` or ``preset`` starts from that preset's config,
    as :func:`make_spec` does.
    """
    spec = base or RunSpec()
    own = tuple(f.name for f in dataclasses.fields(RunSpec))
    for layer in layers:
        unknown_fields(RunSpec.KIND, layer, own)
        spec = make_spec(spec, **layer)
    return spec
