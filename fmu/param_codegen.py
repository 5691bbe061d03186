"""C parameter validation of the native FMUs, generated from the one parameter table.

:func:`validation_sources` writes, for one model, ``cpw_params.h`` and ``cpw_params.c`` with

.. code-block:: c

    int cpw_validate_parameters(const cpw_instance *c, char *err, size_t n);

which checks the model's FMU parameters exactly as :func:`cpmodel.parameters.check_parameters`
does: every single check in table order (Real: finite, then the model's range; Integer: the
choices or the range), then the cross rules of :func:`cpmodel.parameters.rules_of` in order
(a parameter the model lacks takes its table default, as in Python). It returns 0, or 1 with
the message of the first failing check in ``err`` — byte for byte the text of the Python
:class:`~cpmodel.errors.InvalidParameterError` (``cpw_repr`` prints values as Python's
``repr``, ``%g`` is Python's ``:g``). Nothing is logged; the caller (``cpw_model_build``)
returns the message to the FMI layer.
"""

from __future__ import annotations

from cpmodel.errors import InvalidParameterError
from cpmodel.parameters import (
    OMEGA_TIME_MAX,
    Parameter,
    Range,
    Rule,
    parameter,
    parameters_of,
    rules_of,
)
from fmu.interface import MODEL_NAMES

__all__ = ["HEADER_NAME", "SOURCE_NAME", "validation_sources"]

#: File names of the generated validation.
HEADER_NAME = "cpw_params.h"
SOURCE_NAME = "cpw_params.c"

_UNIT_TEXT = {"m/s2": "m/s^2", "1": ""}


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(x: float) -> str:
    text = repr(float(x))  # shortest round-trip form: the same double in C
    return text if any(ch in text for ch in ".en") else text + ".0"


def _range_test(var: str, r: Range) -> str:
    lo = f"{var} {'>=' if r.low_inclusive else '>'} {_c_double(r.low)}"
    hi = f"{var} {'<=' if r.high_inclusive else '<'} {_c_double(r.high)}"
    return f"{lo} && {hi}"


def _single_check(p: Parameter, model: str) -> list[str]:
    allowed = _c_string(p.allowed(model))
    name = _c_string(p.name)
    if p.type == "Real":
        lines = [
            f"    /* {p.name}: {p.allowed(model)} */",
            f"    x = c->r[VR_{p.name}];",
            "    if (!isfinite(x)) {",
            f'        cpw_param_error(err, n, {name}, x, "a finite real number", NULL);',
            "        return 1;",
            "    }",
        ]
        r = p.range_of(model)
        if r is not None:
            lines += [
                f"    if (!({_range_test('x', r)})) {{",
                f"        cpw_param_error(err, n, {name}, x, {allowed}, NULL);",
                "        return 1;",
                "    }",
            ]
        return lines
    if p.type == "Integer":
        if p.choices is not None:
            test = " || ".join(f"k == {code}" for code, _ in p.choices)
        else:
            r = p.range_of(model)
            test = "1" if r is None else _range_test("k", r)
        return [
            f"    /* {p.name}: {p.allowed(model)} */",
            f"    k = c->i[VR_{p.name}];",
            f"    if (!({test})) {{",
            f"        cpw_param_error_int(err, n, {name}, k, {allowed});",
            "        return 1;",
            "    }",
        ]
    if p.type == "String":
        return [f"    /* {p.name}: String, length bounded by the FMI setString; its content is "
                "checked where the model reads it */"]
    return [f"    /* {p.name}: Boolean, 0 or 1 by the FMI layer */"]


def _value(name: str, have: set[str]) -> str:
    """C expression of a Real parameter's value (the table default if the model lacks it)."""
    return f"c->r[VR_{name}]" if name in have else _c_double(float(parameter(name).default))


def _rule_check(rule: Rule, have: set[str], subject: str | None = None) -> list[str]:
    """C of one cross rule; ``subject`` overrides the C expression of its subject's value."""
    unit = parameter(rule.subject).unit
    unit = _UNIT_TEXT.get(unit, unit)
    subject = subject if subject is not None else _value(rule.subject, have)
    name = _c_string(rule.subject)
    if rule.kind == "greater":
        other = _value(rule.other, have)
        return [
            f"    /* rule {rule.name}: {rule.subject} > {rule.other} */",
            f"    if (!({subject} > {other})) {{",
            f"        snprintf(allowed, sizeof allowed, "
            f"{_c_string(f'> {rule.other} = %g {unit}')}, {other});",
            f"        cpw_param_error(err, n, {name}, {subject}, allowed, "
            f"{_c_string(rule.detail)});",
            "        return 1;",
            "    }",
        ]
    limit = _c_double(OMEGA_TIME_MAX)
    w = f"sqrt({_value('gravity', have)} / {_value('com_height', have)})"
    return [
        f"    /* rule {rule.name}: sqrt(gravity / com_height) * {rule.subject} <= "
        f"{OMEGA_TIME_MAX:g} */",
        f"    w = {w};",
        f"    if (w * {subject} > {limit}) {{",
        f"        snprintf(allowed, sizeof allowed, "
        f"{_c_string(f'<= {OMEGA_TIME_MAX:g} / omega = %g {unit}')}, {limit} / w);",
        f"        snprintf(detail, sizeof detail, "
        f"{_c_string('omega = sqrt(gravity / com_height) = %g 1/s; ' + rule.detail)}, w);",
        f"        cpw_param_error(err, n, {name}, {subject}, allowed, detail);",
        "        return 1;",
        "    }",
    ]


def validation_sources(model: str) -> dict[str, str]:
    """``{file name: text}`` of the generated C validation of the FMU ``model``."""
    if model not in MODEL_NAMES:
        raise InvalidParameterError("model", model, "one of " + ", ".join(MODEL_NAMES))
    params = parameters_of(model)
    have = {p.name for p in params}
    banner = (f"/* generated by fmu/param_codegen.py from cpmodel/parameters.py ({model}): "
              "do not edit */")  # fmt: skip
    header = "\n".join([
        banner,
        "#ifndef CPW_PARAMS_H",
        "#define CPW_PARAMS_H",
        "",
        "#include <stddef.h>",
        "",
        '#include "cpw_core.h"',
        "",
        f"/* Validate the parameters of {model} (cpmodel.parameters.check_parameters):",
        " * 0 if valid, else 1 with \"`name` must be <allowed>, got <value>\" in err",
        " * (nothing logged). */",
        "int cpw_validate_parameters(const cpw_instance *c, char *err, size_t n);",
        *([
            "",
            "/* The table's checks of the duration parameter DURATION_KEYS[key] for the value x",
            " * (a phase of a footstep plan: cpmodel.footsteps.check_plan): its range, then its",
            " * rules; 0 if valid, else 1 with the message in err. */",
            f"#define CPW_DURATION_KEYS {{{', '.join(_c_string(k) for k in DURATION_KEYS)}}}",
            "int cpw_check_duration(const cpw_instance *c, int key, double x, char *err, "
            "size_t n);",
        ] if all(k in have for k in DURATION_KEYS) else []),
        "",
        "#endif",
        "",
    ])  # fmt: skip
    body = [
        banner,
        "#include <math.h>",
        "#include <stdio.h>",
        "",
        f'#include "{HEADER_NAME}"',
        "",
        "int cpw_validate_parameters(const cpw_instance *c, char *err, size_t n) {",
        "    double x, w;",
        "    int k;",
        "    char allowed[128], detail[160];",
        "    (void)x, (void)w, (void)k, (void)allowed, (void)detail;",
    ]
    for p in params:
        body += _single_check(p, model)
    for rule in rules_of(model):
        body += _rule_check(rule, have)
    body += ["    return 0;", "}", ""]
    if all(k in have for k in DURATION_KEYS):
        body += _duration_checks(model, have)
    return {HEADER_NAME: header, SOURCE_NAME: "\n".join(body)}


#: The duration parameters a footstep plan's phases are checked against (as
#: :func:`cpmodel.footsteps.check_plan`: single support ``step_time``, double supports
#: ``initial_ds_time``, the final phase ``final_ds_time``).
DURATION_KEYS = ("step_time", "initial_ds_time", "final_ds_time")


def _duration_checks(model: str, have: set[str]) -> list[str]:
    """``cpw_check_duration``: the single check and the rules of one duration parameter with
    its value replaced by ``x`` (the other parameters keep the FMU's values)."""
    out = ["int cpw_check_duration(const cpw_instance *c, int key, double x, char *err, "
           "size_t n) {", "    double w;", "    char allowed[128], detail[160];",
           "    (void)c, (void)w, (void)allowed, (void)detail;"]  # fmt: skip
    for key, name in enumerate(DURATION_KEYS):
        p = parameter(name)
        lines = _single_check(p, model)
        lines = [ln for ln in lines if f"x = c->r[VR_{name}];" not in ln]
        out.append(f"    if (key == {key}) {{")
        out += ["    " + ln for ln in lines]
        for rule in rules_of(model):
            if rule.subject == name:
                out += ["    " + ln for ln in _rule_check(rule, have, subject="x")]
        out.append("        return 0;")
        out.append("    }")
    out += ["    snprintf(err, n, \"unknown duration key %d\", key);", "    return 1;", "}", ""]
    return out
