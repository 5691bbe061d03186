r"""The campaign specification (TOML): what varies, how, on which system.

Top-level keys::

    controller = "cpt"          # cpt | cps | preview
    plant = "lip"               # lip | biped
    backend = "inprocess"       # inprocess | fmu | native (the biped: fmu or native)
    samples = 100               # random draws per grid point (>= 1)
    seed = 1                    # sample i draws from numpy.random.default_rng((seed, i))
    support_polygon = true      # false: the ideal LIP without the support polygon
                                #   (in-process, cpt/cps; cpmodel's loop without projection)
    extra_time = 2.0            # simulated time after the plan [s] (so that divergence shows)
    time_limit = 120.0          # per-sample wall-time limit [s] (then its worker is restarted)
    max_tries = 2               # runs of a sample that crashes or hangs before it is recorded
    chunk_size = 16             # samples per Dask task (a failed chunk is rerun sample by sample)

    [vary.zmp_lag]              # one table per varied quantity, exactly one of:
    grid = [0.0, 0.1, 0.2]      #   grid = [...]      a full-factorial axis
    [vary.com_bias_x]           #   uniform = [lo, hi]   (lo < hi; Real parameters)
    uniform = [-0.01, 0.01]     #   normal = [mean, std] (std >= 0; Real parameters)
                                #   choice = [...]    (drawn with equal probability)
    [fixed]                     # constant values
    mass = 60.0
    "plant.com_height" = 0.85   # model error: the plant's COM height != the controller's

NAMES (:func:`name_kind`): a parameter of the one parameter table (:mod:`cpmodel.parameters`)
that the chosen system has: a plan parameter (:class:`~cpmodel.gait.GaitParameters`: ``dT``,
``step_time``, ``com_height``, ...; ``com_height``/``gravity`` apply to controller and plant
alike), a plant parameter (LIP: :class:`~cpmodel.plant.LipPlantParameters`: ``zmp_lag``,
``com_bias_x``, ``mass``; biped: the ``BipedPlant`` parameters), a perturbation
(:class:`~cpmodel.perturbed.PlantPerturbation`: ``com_noise_std``, ``com_vel_noise_std``,
``noise_seed``, ``control_delay``; every plant and backend but the in-process preview: the
in-process CP loop models them (:mod:`cpmodel.perturbed`), the FMU backends apply them on the
connections with the same numbers (:mod:`fmu.cosim`)), a push field (``push_fx``,
``push_fy`` [N], ``push_t0``, ``push_duration`` [s]), or ``plant.com_height`` /
``plant.gravity`` (model error; LIP only). With noise and no ``noise_seed`` given, each sample
draws its own seed. Every bound and value is checked against the table before anything runs
(:class:`~cpmodel.errors.InvalidParameterError`, the command's exit code 2).

``plan`` (optional): a footstep plan (docs/footsteps.md) every sample walks instead of the
straight plan: the path of a JSON or TOML plan file (relative to the spec's folder) or an
inline table in the footstep format; the varied plan parameters then set everything but the
steps (``n_steps``, ``step_length`` and ``first_swing`` cannot be varied with a plan). The
plan is read and checked when the spec is loaded, and shipped to the workers as its JSON
text (:func:`verification.campaign.tasks.build_plan`).
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cpmodel.errors import InvalidParameterError
from cpmodel.footsteps import FootstepPlan
from cpmodel.gait import GaitPlan
from cpmodel.parameters import check_parameter, parameter, parameters_of

__all__ = [
    "BACKENDS",
    "CONTROLLERS",
    "DISTRIBUTIONS",
    "MAX_EXTRA_TIME",
    "PLANTS",
    "PLAN_HOOK",
    "PUSH_FIELDS",
    "CampaignSpec",
    "Distribution",
    "load_spec",
    "name_kind",
    "parse_spec",
    "spec_toml",
]

#: Largest simulated time after the plan [s] (campaigns' ``extra_time``, ``cpwalk cosim
#: --extra-time``).
MAX_EXTRA_TIME = 60.0
CONTROLLERS = ("cpt", "cps", "preview")
PLANTS = ("lip", "biped")
BACKENDS = ("inprocess", "fmu", "native")
DISTRIBUTIONS = ("uniform", "normal", "choice", "grid")
#: Push fields: name -> (default, allowed range text, low, high).
PUSH_FIELDS: dict[str, tuple[float, str, float, float]] = {
    "push_fx": (0.0, "in [-1e4, 1e4] N", -1e4, 1e4),
    "push_fy": (0.0, "in [-1e4, 1e4] N", -1e4, 1e4),
    "push_t0": (2.0, "in [0, 1e4] s", 0.0, 1e4),
    "push_duration": (0.1, "in [0, 60] s", 0.0, 60.0),
}
#: The ``plan`` key: a footstep plan for every sample (``tasks.build_plan``).
PLAN_HOOK = "plan"
#: Plan parameters a footstep plan replaces (it has its own steps).
_PLAN_STEPS = ("n_steps", "step_length", "first_swing")
#: Model-error names: the plant's value of a parameter shared with the controller.
MODEL_ERROR = ("plant.com_height", "plant.gravity")

_TOP = {"controller", "plant", "backend", "samples", "seed", "support_polygon", "extra_time",
        "time_limit", "max_tries", "chunk_size", "vary", "fixed", PLAN_HOOK}  # fmt: skip
Kind = Literal["plan", "plant", "perturbation", "push", "model_error"]


@dataclass(frozen=True)
class Distribution:
    """How one quantity varies.

    Parameters
    ----------
    kind : {"uniform", "normal", "choice", "grid"}
    args : tuple
        ``uniform``: (lo, hi); ``normal``: (mean, std); ``choice``/``grid``: the values.
    """

    kind: str
    args: tuple[Any, ...]


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign specification (module docstring).

    ``vary`` keeps the order of the spec file (the order of the random draws and of the grid
    axes); ``source`` is the TOML text, ``digest`` its SHA-256 over the parsed content.
    """

    controller: str
    plant: str
    backend: str
    samples: int
    seed: int
    vary: tuple[tuple[str, Distribution], ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    support_polygon: bool = True
    extra_time: float = 2.0
    time_limit: float = 120.0
    max_tries: int = 2
    chunk_size: int = 16
    plan: str = ""  # a footstep plan's JSON text ("": the straight plan)
    source: str = field(default="", compare=False)

    @property
    def grid_axes(self) -> tuple[tuple[str, tuple[Any, ...]], ...]:
        """The ``grid`` axes in spec order."""
        return tuple((n, d.args) for n, d in self.vary if d.kind == "grid")

    @property
    def random(self) -> tuple[tuple[str, Distribution], ...]:
        """The drawn quantities in spec order."""
        return tuple((n, d) for n, d in self.vary if d.kind != "grid")

    @property
    def n_grid(self) -> int:
        """Number of grid points (1 without grid axes)."""
        return math.prod(len(v) for _, v in self.grid_axes)

    @property
    def n_samples(self) -> int:
        """Total samples: ``samples`` per grid point."""
        return self.samples * self.n_grid

    @property
    def varied(self) -> tuple[str, ...]:
        """Names of the varied quantities (the table's columns after ``sample``)."""
        return tuple(n for n, _ in self.vary)

    @property
    def draws_noise_seed(self) -> bool:
        """Each sample draws its own ``noise_seed`` (noise set, no seed given)."""
        names = set(self.varied) | {n for n, _ in self.fixed}
        return bool(names & {"com_noise_std", "com_vel_noise_std"}) and "noise_seed" not in names

    @property
    def digest(self) -> str:
        """SHA-256 of the content (what ``--resume`` checks)."""
        content = {k: getattr(self, k) for k in ("controller", "plant", "backend", "samples",
                   "seed", "support_polygon", "extra_time", "time_limit", "max_tries",
                   "plan")}  # fmt: skip
        content["vary"] = [[n, d.kind, list(d.args)] for n, d in self.vary]
        content["fixed"] = [list(x) for x in self.fixed]
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def _choose(key: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise InvalidParameterError(key, value, "one of " + ", ".join(allowed))
    return str(value)


def _int(key: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InvalidParameterError(key, value, f"an integer in [{low}, {high}]")
    return int(value)


def _real(key: str, value: Any, low: float, high: float, low_open: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not (value > low if low_open else value >= low) or value > high:
        lb = "(" if low_open else "["
        raise InvalidParameterError(key, value, f"a number in {lb}{low:g}, {high:g}]")
    return float(value)


def _plant_model(plant: str) -> str:
    return "LipPlantParameters" if plant == "lip" else "BipedPlant"


def name_kind(name: str, plant: str, backend: str) -> Kind:
    """What ``name`` is on the system (``plant``, ``backend``).

    Raises
    ------
    InvalidParameterError
        Unknown name, or a name the chosen plant/backend does not have.
    """
    if name in PUSH_FIELDS:
        return "push"
    if name in MODEL_ERROR:
        if plant != "lip":
            raise InvalidParameterError(name, plant, "the plant 'lip'",
                                        "the biped's COM height is its own model")  # fmt: skip
        return "model_error"
    plan_names = {p.name for p in parameters_of("GaitParameters")}
    plant_names = {p.name for p in parameters_of(_plant_model(plant))}
    perturb = {p.name for p in parameters_of("PlantPerturbation")}
    if name in perturb:  # in-process: cpmodel.perturbed; FMUs: the master (fmu.cosim)
        return "perturbation"
    if name in plan_names:
        return "plan"
    if name in plant_names and name not in ("Ts",):
        return "plant"
    try:
        parameter(name)
    except InvalidParameterError:
        raise InvalidParameterError(
            name, None, "a parameter of cpmodel.parameters, a push field (" +
            ", ".join(PUSH_FIELDS) + ") or " + " / ".join(MODEL_ERROR), "unknown name",
        ) from None  # fmt: skip
    raise InvalidParameterError(name, f"plant {plant!r}", "a parameter of the plan or of "
                                f"the plant {plant!r}", "the chosen system has no such "
                                "parameter")  # fmt: skip


def _table_name(name: str) -> str:
    return name.split(".", 1)[1] if name in MODEL_ERROR else name


def check_value(name: str, value: Any, plant: str, backend: str) -> Any:
    """Validate one value of ``name`` (table range, push range); returns it normalised."""
    kind = name_kind(name, plant, backend)
    if kind == "push":
        _, text, lo, hi = PUSH_FIELDS[name]
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or not lo <= value <= hi:
            raise InvalidParameterError(name, value, text)
        return float(value)
    model = _plant_model(plant) if kind in ("plant", "model_error") else (
        "PlantPerturbation" if kind == "perturbation" else None)
    p = parameter(_table_name(name))
    if p.type == "Real" and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return check_parameter(p.name, value, model)


def _distribution(name: str, table: Any, plant: str, backend: str) -> Distribution:
    key = f"vary.{name}"
    if not isinstance(table, Mapping) or len(table) != 1 or next(iter(table)) not in DISTRIBUTIONS:
        raise InvalidParameterError(key, table, "a table with exactly one of " +
                                    ", ".join(DISTRIBUTIONS))  # fmt: skip
    kind, args = next(iter(table.items()))
    if not isinstance(args, list) or not args:
        raise InvalidParameterError(f"{key}.{kind}", args, "a non-empty list")
    name_kind(name, plant, backend)  # unknown names first
    is_real = name in PUSH_FIELDS or parameter(_table_name(name)).type == "Real"
    if kind in ("uniform", "normal"):
        if len(args) != 2:
            raise InvalidParameterError(f"{key}.{kind}", args, "two numbers")
        if not is_real:
            raise InvalidParameterError(f"{key}.{kind}", args, "choice or grid",
                                        f"{name} is not a real parameter")  # fmt: skip
        a, b = (_real(f"{key}.{kind}", x, -math.inf, math.inf) for x in args)
        if kind == "uniform":
            if not a < b:
                raise InvalidParameterError(f"{key}.uniform", args, "[lo, hi] with lo < hi")
            check_value(name, a, plant, backend)
            check_value(name, b, plant, backend)
        else:
            if b < 0:
                raise InvalidParameterError(f"{key}.normal", args, "[mean, std] with std >= 0")
            check_value(name, a, plant, backend)
        return Distribution(kind, (a, b))
    values = tuple(check_value(name, v, plant, backend) for v in args)
    if kind == "grid" and len(set(values)) != len(values):
        raise InvalidParameterError(f"{key}.grid", args, "distinct values")
    return Distribution(kind, values)


def _footstep_plan(value: Any, folder: Path | None) -> str:
    """The JSON text of the spec's ``plan`` (a file path or an inline table), checked."""
    if isinstance(value, str):
        path = Path(value)
        if folder is not None and not path.is_absolute():
            path = folder / path
        fp = FootstepPlan.from_file(path)
    elif isinstance(value, Mapping):
        fp = FootstepPlan.from_dict(dict(value))
    else:
        raise InvalidParameterError(PLAN_HOOK, value, "a plan file's path or an inline table")
    text = fp.to_json()
    GaitPlan.from_footsteps(text)  # feasible with the default parameters
    return text


_BARE_KEY = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def _toml_key(key: str) -> str:
    return key if key and set(key) <= _BARE_KEY else json.dumps(key)


def _toml_value(key: str, value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        x = float(value)  # NumPy floats too (their repr is "np.float64(...)")
        return repr(x) if math.isfinite(x) else str(x)  # inf, -inf, nan
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(key, v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(k, v)}"
                               for k, v in value.items()) + "}"  # fmt: skip
    raise InvalidParameterError(key, value, "a TOML value (bool, number, string, array, table)")


def spec_toml(data: Mapping[str, Any]) -> str:
    """The TOML text of a spec given as a mapping (what ``DIR/spec.toml`` holds when a
    campaign is run from Python): ``tomllib.loads(spec_toml(d))`` parses to ``d``.

    Parameters
    ----------
    data : Mapping
        A spec as :func:`parse_spec` takes it.
    """
    def table(prefix: str, d: Mapping[str, Any]) -> list[str]:
        lines = [f"{_toml_key(k)} = {_toml_value(k, v)}" for k, v in d.items()
                 if not isinstance(v, Mapping)]  # fmt: skip
        for k, v in d.items():
            if isinstance(v, Mapping):
                name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
                lines += ["", f"[{name}]", *table(name, v)]
        return lines

    return "\n".join(table("", data)).lstrip("\n") + "\n"


def parse_spec(
    data: Mapping[str, Any], source: str = "", folder: Path | None = None
) -> CampaignSpec:
    """Validate a parsed TOML spec (module docstring); ``folder`` resolves a relative
    ``plan`` path.

    Raises
    ------
    InvalidParameterError
        Any problem, named (key, value, allowed).
    """
    for key in data:
        if key not in _TOP:
            raise InvalidParameterError(key, data[key], "a key of " + ", ".join(sorted(_TOP)),
                                        "unknown key")  # fmt: skip
    plan = _footstep_plan(data[PLAN_HOOK], folder) if PLAN_HOOK in data else ""
    for key in ("controller", "plant", "backend", "samples", "seed"):
        if key not in data:
            raise InvalidParameterError(key, None, "given", "a required key")
    controller = _choose("controller", data["controller"], CONTROLLERS)
    plant = _choose("plant", data["plant"], PLANTS)
    backend = _choose("backend", data["backend"], BACKENDS)
    if plant == "biped" and backend == "inprocess":
        raise InvalidParameterError("backend", backend, "'fmu' or 'native' for the plant 'biped'")
    polygon = data.get("support_polygon", True)
    if not isinstance(polygon, bool):
        raise InvalidParameterError("support_polygon", polygon, "true or false")
    if not polygon and (backend != "inprocess" or controller == "preview"):
        raise InvalidParameterError("support_polygon", polygon, "true unless backend = "
                                    "'inprocess' and controller = 'cpt' or 'cps'")  # fmt: skip
    vary_t = data.get("vary", {})
    fixed_t = data.get("fixed", {})
    for key, t in (("vary", vary_t), ("fixed", fixed_t)):
        if not isinstance(t, Mapping):
            raise InvalidParameterError(key, t, "a table")
    if not vary_t:
        raise InvalidParameterError("vary", vary_t, "at least one [vary.NAME] table")
    vary = tuple((n, _distribution(n, t, plant, backend)) for n, t in vary_t.items())
    fixed = tuple((n, check_value(n, v, plant, backend)) for n, v in fixed_t.items())
    if plan:
        for name in (*vary_t, *fixed_t):
            if name in _PLAN_STEPS:
                raise InvalidParameterError(name, "varied or fixed", "absent with a plan",
                                            "the footstep plan has its own steps")  # fmt: skip
    both = set(vary_t) & set(fixed_t)
    if both:
        name = sorted(both)[0]
        raise InvalidParameterError(name, fixed_t[name], "either varied or fixed, not both")
    perturbed = any(name_kind(n, plant, backend) == "perturbation"
                    for n in (*vary_t, *fixed_t))  # fmt: skip
    if perturbed and not polygon:
        raise InvalidParameterError("support_polygon", polygon, "true with noise or delay")
    if controller == "preview" and backend == "inprocess" and (perturbed or any(
            n in MODEL_ERROR for n in (*vary_t, *fixed_t))):
        raise InvalidParameterError("controller", controller, "cpt or cps with noise, delay "
                                    "or model error in-process")  # fmt: skip
    return CampaignSpec(
        controller=controller, plant=plant, backend=backend,
        samples=_int("samples", data["samples"], 1, 10**7),
        seed=_int("seed", data["seed"], 0, 2**63 - 1),
        vary=vary, fixed=fixed, support_polygon=polygon,
        extra_time=_real("extra_time", data.get("extra_time", 2.0), 0.0, MAX_EXTRA_TIME),
        time_limit=_real("time_limit", data.get("time_limit", 120.0), 0.0, 86400.0,
                         low_open=True),
        max_tries=_int("max_tries", data.get("max_tries", 2), 1, 10),
        chunk_size=_int("chunk_size", data.get("chunk_size", 16), 1, 10**5),
        plan=plan,
        source=source or spec_toml(data),
    )  # fmt: skip


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and validate a TOML spec file.

    Raises
    ------
    InvalidParameterError
        Unreadable file, TOML syntax error, or any problem of :func:`parse_spec`.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InvalidParameterError("SPEC", str(path), "a readable TOML file", str(exc)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidParameterError("SPEC", str(path), "valid TOML", str(exc)) from None
    return parse_spec(data, text, path.parent)
