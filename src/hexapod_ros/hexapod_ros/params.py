"""Parameter declaration with descriptors: type, description, range, read-only.

Nodes declare every parameter through :func:`declare`, read them once into a frozen,
validated dataclass, and validate dynamic updates in an on-set callback that only
checks and returns a reason (:func:`reject`/:func:`accept`).
"""
from __future__ import annotations

from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)


def declare(node, name: str, default, description: str, *, read_only: bool = False,
            min_value=None, max_value=None, step=None, choices=None):
    """Declare ``name`` with a descriptor and return its value.

    ``min_value``/``max_value`` become a FloatingPointRange or IntegerRange (inclusive),
    which rcl enforces on every later set; ``choices`` (strings) are listed in the
    description and must be checked by the node's on-set callback.
    """
    text = description
    if choices:
        text += ' One of: ' + ', '.join(choices) + '.'
    desc = ParameterDescriptor(description=text, read_only=read_only)
    if min_value is not None or max_value is not None:
        if isinstance(default, bool):
            raise TypeError(f'{name}: a range makes no sense for a bool')
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(
                from_value=int(min_value if min_value is not None else -(2**63)),
                to_value=int(max_value if max_value is not None else 2**63 - 1),
                step=int(step or 0))]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(min_value if min_value is not None else -1e300),
                to_value=float(max_value if max_value is not None else 1e300),
                step=float(step or 0.0))]
    try:
        value = node.declare_parameter(name, default, desc).value
    except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
        # A wrong type or an out-of-range value from the command line or a params
        # file is a user error: say which parameter and what it expects.
        raise ValueError(f'parameter {name}: {exc}') from None
    if choices and value not in choices:
        raise ValueError(f'parameter {name}={value!r}: must be one of {", ".join(choices)}')
    return value


def accept() -> SetParametersResult:
    return SetParametersResult(successful=True)


def reject(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def declare_group(node, prefix: str, defaults: dict, description: str, *,
                  read_only: bool = False) -> dict:
    """Declare ``prefix.key`` for every key of ``defaults``; return {key: value}.

    Used for parameter groups that a library dataclass validates as a whole, e.g.
    ``Geometry.from_params(declare_group(node, 'geometry', DEFAULT_PARAMS, ..., read_only=True))``:
    every node that needs the joint layout declares the same names, so one params file
    (config/geometry.yaml, node wildcard ``/**``) configures them all.
    """
    return {key: declare(node, f'{prefix}.{key}', default, f'{description}: {key}.',
                         read_only=read_only)
            for key, default in defaults.items()}
