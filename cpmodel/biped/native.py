"""The biped's whole-body layer in C (``cpmodel/biped/csrc``), built and loaded through ctypes.

The whole-body layer (FT-sensor ZMP, kinematic COM estimate, position-based ZMP controller,
whole-body IK, the plant's control period, settling, falls, contacts and state) has one
implementation, ``csrc/cpw_biped.c`` on MuJoCo's C API. The Python plant
(:class:`cpmodel.biped.BipedPlant`, :class:`~cpmodel.biped.WholeBodyIK`,
:class:`~cpmodel.biped.ZmpController`, :func:`~cpmodel.biped.foot_cop`) calls it through
``ctypes`` on the ``MjModel``/``MjData`` of the ``mujoco`` bindings (their ``_address``); the
native ``BipedPlant`` FMU compiles the same files (:func:`write_sources`) against the same
``libmujoco``.

Two files are generated here, from their one source:

* ``cpw_biped_config.h``: the defaults of :class:`~cpmodel.biped.BipedParameters`, the input
  names and start values (:data:`~cpmodel.biped.BIPED_INPUT_START`), ``MAX_STEP`` and the
  damping of the IK, the largest ZMP feedback gain, the sensor height, the largest push and
  the stance hold's ``dT``;
* ``cpw_biped_functions.c``: eq. (7) (:func:`cpmodel.lip.build_capture_point`) and eq. (12)
  (:func:`cpmodel.cp_control.build_cp_control_law`) as C by CasADi's code generator (the
  Functions ``capture_point`` and ``cp_control_law``).

The library is compiled once per source into the cache (:func:`cpmodel.codegen.cache_dir`),
linked to the wheel's ``libmujoco.so`` (the one the ``mujoco`` module has loaded, so both
share one MuJoCo).
"""

from __future__ import annotations

import ctypes
import os
import tempfile
from dataclasses import fields
from functools import cache
from pathlib import Path

import casadi as ca
import mujoco

from cpmodel.codegen import _compiler, cached_library
from cpmodel.errors import CompilerUnavailableError

__all__ = [
    "COMPILE_FLAGS",
    "C_SOURCE_DIR",
    "HAND_WRITTEN",
    "MUJOCO_LIBRARY",
    "library",
    "mujoco_include_dir",
    "write_sources",
]

#: The hand-written C of the whole-body layer.
C_SOURCE_DIR: Path = Path(__file__).parent / "csrc"
#: Its files (in ``C_SOURCE_DIR``).
HAND_WRITTEN: tuple[str, ...] = ("cpw_biped.c", "cpw_biped.h")
#: The generated files (:func:`write_sources`).
GENERATED: tuple[str, ...] = ("cpw_biped_config.h", "cpw_biped_functions.c")
#: The C files to compile, in order.
C_FILES: tuple[str, ...] = ("cpw_biped.c", "cpw_biped_functions.c")
#: Compiler flags (``-ffp-contract=off``: no fused multiply-add, so that the results do not
#: depend on the compiler's contraction choices).
COMPILE_FLAGS: tuple[str, ...] = ("-O2", "-std=c99", "-ffp-contract=off", "-fPIC", "-Wall")
#: File name of MuJoCo's C library in the ``mujoco`` wheel (its soname).
MUJOCO_LIBRARY: str = f"libmujoco.so.{mujoco.__version__}"


def mujoco_dir() -> Path:
    """Folder of the ``mujoco`` wheel (``libmujoco.so.*`` and ``include/``)."""
    return Path(mujoco.__file__).parent


def mujoco_include_dir() -> Path:
    """MuJoCo's C headers shipped in the wheel (``include/``, holding ``mujoco/mujoco.h``)."""
    return mujoco_dir() / "include"


def mujoco_library() -> Path:
    """Path of MuJoCo's C library in the wheel."""
    return mujoco_dir() / MUJOCO_LIBRARY


def _c_float(x: float) -> str:
    return repr(float(x))


def config_header() -> str:
    """Text of ``cpw_biped_config.h`` (see the module docstring)."""
    from cpmodel.biped.ik import IK_DAMPING, MAX_STEP
    from cpmodel.biped.model import (
        BIPED_INPUT_NAMES,
        BIPED_INPUT_START,
        MAX_PUSH_FORCE,
        MODEL_FOOT_LENGTH,
        MODEL_FOOT_WIDTH,
        SENSOR_HEIGHT,
        BipedParameters,
    )
    from cpmodel.biped.plant import STANCE_HOLD_DT
    from cpmodel.biped.zmp import MAX_ZMP_FEEDBACK

    p = BipedParameters()
    order = ("com_height", "gravity", "com_bias", "stance_width", "control_period",
             "physics_timestep", "zmp_feedback", "zmp_filter_time", "settle_time", "fall_tilt",
             "fall_height_ratio", "min_normal_force", "contact_force", "foot_flattening",
             "foot_tilt_deadband", "ankle_leak_time", "ankle_max_offset",
             "balance_height_stiffness", "balance_height_damping", "balance_torso_stiffness",
             "balance_torso_damping", "swing_servo_share", "cop_margin", "ik_iterations",
             "stabilizer", "torque_control")  # fmt: skip
    known = {f.name for f in fields(BipedParameters)} - {"foot_length", "foot_width"}
    if set(order) != known:  # a new field needs its place in cpw_biped_params
        raise RuntimeError(f"cpw_biped_params does not match BipedParameters: {sorted(known)}")
    parts = []
    for name in order:
        v = getattr(p, name)
        if name == "com_bias":
            parts.append("{" + ", ".join(_c_float(x) for x in v) + "}")
        elif name in ("ik_iterations", "stabilizer", "torque_control"):
            parts.append(str(int(v)))
        else:
            parts.append(_c_float(v))
    names = ", ".join(f'"{n}"' for n in BIPED_INPUT_NAMES)
    start = ", ".join(_c_float(x) for x in BIPED_INPUT_START)
    return "\n".join([
        "/* generated by cpmodel/biped/native.py from cpmodel.biped: do not edit */",
        "#ifndef CPW_BIPED_CONFIG_H",
        "#define CPW_BIPED_CONFIG_H",
        "/* cpmodel.biped.BipedParameters() in cpw_biped_params order */",
        f"#define CPW_BIPED_DEFAULTS {{{', '.join(parts)}}}",
        f"#define CPW_INPUT_NAMES {{{names}}}",
        f"#define CPW_INPUT_START {{{start}}}",
        f"#define CPW_MAX_STEP {_c_float(MAX_STEP)}",
        f"#define CPW_IK_DAMPING {_c_float(IK_DAMPING)}",
        f"#define CPW_MAX_ZMP_FEEDBACK {_c_float(MAX_ZMP_FEEDBACK)}",
        f"#define CPW_SENSOR_HEIGHT {_c_float(SENSOR_HEIGHT)}",
        f"#define CPW_MAX_PUSH_FORCE {_c_float(MAX_PUSH_FORCE)}",
        f"#define CPW_STANCE_HOLD_DT {_c_float(STANCE_HOLD_DT)}",
        f"#define CPW_SOLE_HALF_LENGTH {_c_float(0.5 * MODEL_FOOT_LENGTH)}",
        f"#define CPW_SOLE_HALF_WIDTH {_c_float(0.5 * MODEL_FOOT_WIDTH)}",
        "#endif",
        "",
    ])  # fmt: skip


def functions_source() -> str:
    """Text of ``cpw_biped_functions.c``: eqs. (7) and (12) as CasADi-generated C."""
    from cpmodel.cp_control import build_cp_control_law
    from cpmodel.lip import build_capture_point

    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator("cpw_biped_functions.c", {
            "with_header": False, "casadi_real": "double", "casadi_int": "long long"})
        gen.add(build_capture_point())
        gen.add(build_cp_control_law())
        gen.generate(tmp + os.sep)
        return Path(tmp, "cpw_biped_functions.c").read_text()


def write_sources(directory: str | Path) -> list[Path]:
    """Write the whole-body layer's C (hand-written and generated) into ``directory``.

    Parameters
    ----------
    directory : str or Path
        Existing folder (e.g. an FMU's ``sources/``).

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(directory)
    written = []
    for name in HAND_WRITTEN:
        target = out / name
        target.write_text((C_SOURCE_DIR / name).read_text())
        written.append(target)
    for name, text in zip(GENERATED, (config_header(), functions_source()), strict=True):
        target = out / name
        target.write_text(text)
        written.append(target)
    return written


def _library_path() -> Path:
    cc = _compiler()
    if cc is None:
        raise CompilerUnavailableError(
            "the biped's whole-body layer is C (cpmodel/biped/csrc): no C compiler found "
            "(install gcc or set $CC)")  # fmt: skip
    texts = [(C_SOURCE_DIR / n).read_text() for n in HAND_WRITTEN]
    texts += [config_header(), functions_source()]
    mj = mujoco_dir()

    def command(tmp: Path, out: Path) -> list[str]:
        write_sources(tmp)
        return [cc, *COMPILE_FLAGS, "-shared", "-o", str(out),
                *(str(tmp / f) for f in C_FILES), f"-I{tmp}", f"-I{mujoco_include_dir()}",
                f"-L{mj}", f"-l:{MUJOCO_LIBRARY}", f"-Wl,-rpath,{mj}", "-lm"]  # fmt: skip

    return cached_library("cpw_biped", [*texts, *COMPILE_FLAGS, str(mujoco_library())],
                          command, "the biped's whole-body layer")  # fmt: skip


_P = ctypes.c_void_p
_D = ctypes.POINTER(ctypes.c_double)
_PROTOTYPES: dict[str, tuple[object, list[object]]] = {
    "cpw_foot_cop": (ctypes.c_double, [_D, _D, _D, _D, ctypes.c_double, ctypes.c_double, _D,
                                       ctypes.c_double, _D]),
    "cpw_combine_cops": (ctypes.c_int, [_D, _D, ctypes.c_double, ctypes.c_double,
                                        ctypes.c_double, _D]),
    "cpw_zmp_init": (ctypes.c_int, [_P, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                    ctypes.c_double]),
    "cpw_zmp_reset": (None, [_P, _D, _D]),
    "cpw_zmp_update": (None, [_P, _D, _D, _D]),
    "cpw_ik_init": (ctypes.c_int, [_P, _P, _P, ctypes.c_double, ctypes.c_char_p,
                                   ctypes.c_size_t]),
    "cpw_ik_set_qpos": (None, [_P, _D]),
    "cpw_ik_set_yaw_targets": (None, [_P, ctypes.c_double, ctypes.c_double]),
    "cpw_ik_residual": (ctypes.c_double, [_P, _D, _D, _D]),
    "cpw_ik_newton_step": (None, [_P]),
    "cpw_ik_solve": (ctypes.c_double, [_P, _D, _D, _D, ctypes.c_int, ctypes.c_double,
                                       ctypes.POINTER(ctypes.c_int)]),
    "cpw_ik_track": (None, [_P, _D, _D, _D, ctypes.c_int, ctypes.c_double, ctypes.c_double]),
    "cpw_torso_yaw": (ctypes.c_double, [ctypes.c_double, ctypes.c_double]),
    "cpw_estimator_init": (ctypes.c_int, [_P, _P, _P, ctypes.c_double, ctypes.c_double,
                                          ctypes.c_char_p, ctypes.c_size_t]),
    "cpw_estimate": (None, [_P, _D, _D, _D, _D, _D, ctypes.c_int, _D, _D]),
    "cpw_biped_init": (ctypes.c_int, [_P, _P, _P, _P, _P, _P, ctypes.c_char_p,
                                      ctypes.c_size_t]),
    "cpw_biped_step": (ctypes.c_int, [_P, ctypes.c_int, _D, ctypes.c_char_p, ctypes.c_size_t]),
    "cpw_biped_outputs": (None, [_P, _D]),
    "cpw_biped_torso_tilt": (ctypes.c_double, [_P]),
    "cpw_tilt_of_quat": (ctypes.c_double, [_D]),
    "cpw_biped_state_size": (ctypes.c_int, [_P]),
    "cpw_biped_state_size_of": (ctypes.c_int, [_P]),
    "cpw_biped_get_state": (None, [_P, _D]),
    "cpw_biped_set_state": (ctypes.c_int, [_P, _D]),
    "cpw_biped_struct_sizes": (None, [ctypes.POINTER(ctypes.c_size_t)]),
    "cpw_biped_profile": (None, [_P, ctypes.c_int, _D]),
    "cpw_biped_set_refresh_kinematics": (None, [_P, ctypes.c_int]),
}


@cache
def library() -> ctypes.CDLL:
    """The compiled whole-body layer (built on first use), with its prototypes set.

    Raises
    ------
    CompilerUnavailableError
        If no C compiler is found or compilation fails.
    """
    lib = ctypes.CDLL(str(_library_path()))
    for name, (restype, argtypes) in _PROTOTYPES.items():
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
    return lib


@cache
def struct_sizes() -> tuple[int, int, int, int]:
    """``sizeof`` of ``cpw_zmp``, ``cpw_ik``, ``cpw_estimator``, ``cpw_biped`` [bytes]."""
    out = (ctypes.c_size_t * 4)()
    library().cpw_biped_struct_sizes(out)
    return tuple(int(x) for x in out)  # type: ignore[return-value]


def pointer(array: object) -> ctypes._Pointer:
    """``double *`` of a contiguous float64 NumPy array (no copy)."""
    return array.ctypes.data_as(_D)  # type: ignore[attr-defined]


class BipedParamsC(ctypes.Structure):
    """``cpw_biped_params`` of ``cpw_biped.h`` (the field order is the C struct's)."""

    _fields_ = [(name, ctypes.c_double) for name in ("com_height", "gravity")] + [
        ("com_bias", ctypes.c_double * 2)] + [(name, ctypes.c_double) for name in (
            "stance_width", "control_period", "physics_timestep", "zmp_feedback",
            "zmp_filter_time", "settle_time", "fall_tilt", "fall_height_ratio",
            "min_normal_force", "contact_force", "foot_flattening", "foot_tilt_deadband",
            "ankle_leak_time", "ankle_max_offset", "balance_height_stiffness",
            "balance_height_damping", "balance_torso_stiffness", "balance_torso_damping",
            "swing_servo_share", "cop_margin")] + [
        ("ik_iterations", ctypes.c_int), ("stabilizer", ctypes.c_int),
        ("torque_control", ctypes.c_int)]  # fmt: skip


def c_params(params: object) -> BipedParamsC:
    """The C parameter struct of a :class:`~cpmodel.biped.BipedParameters`."""
    c = BipedParamsC()
    for name, _ in BipedParamsC._fields_:
        value = getattr(params, name)
        if name == "com_bias":
            c.com_bias[0], c.com_bias[1] = (float(v) for v in value)
        else:
            setattr(c, name, value)
    return c
