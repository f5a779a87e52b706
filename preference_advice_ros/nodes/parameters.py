"""Declaring node parameters with descriptors and ranges, and refusing bad values clearly.

rclpy already refuses a YAML or command-line value outside a declared range, but its
message ("Invalid parameter value (99) for parameter. Reason: ...") is easy to misread and
the exception ends the process with a traceback. Nodes declare their parameters through
`declare`, and `main` functions turn any `ParameterError` into one line on stderr naming
the parameter, and exit code 2.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from preference_advice_ros.core.params import describe

#: Exit code of a node refused at start because of a bad parameter.
EXIT_BAD_PARAMETER = 2


class ParameterError(ValueError):
    """A node parameter has a value the node cannot run with."""

    def __init__(self, node_name: str, parameter: str, reason: str) -> None:
        self.node_name = node_name
        self.parameter = parameter
        self.reason = reason
        super().__init__(f'{node_name}: parameter {parameter!r}: {reason}')


class ParamsFileError(ParameterError):
    """A `--params-file` that rcl read without complaint but that sets no parameter."""

    def __init__(self, path: str, reason: str) -> None:
        ValueError.__init__(self, f'parameter file {path} {reason}')
        self.node_name = ''
        self.parameter = '--params-file'
        self.reason = reason


#: What a ROS parameter file holds, for the messages.
_PARAMS_FILE_SHAPE = ('a ROS parameter file maps node names (or /**) to a `ros__parameters:` '
                      'mapping')


def _holds_parameters(value: Any) -> bool:
    """A node's entry: `ros__parameters`, or namespaces nesting down to one."""
    if not isinstance(value, dict) or not value:
        return False
    return 'ros__parameters' in value or all(_holds_parameters(v) for v in value.values())


def params_file_problem(path: str) -> str:
    """Why the YAML file `path` is not a ROS parameter file, or '' (also when unreadable).

    rcl refuses most such files itself; it takes an empty file, a scalar, `{}` and a node
    without `ros__parameters` as setting nothing, and the node then ran on its defaults.
    """
    try:
        with open(path, encoding='utf-8') as handle:
            data = yaml.safe_load(handle)
    except (OSError, UnicodeError, yaml.YAMLError):
        return ''  # rcl has said so already, or will
    if data is None:
        return f'is empty, so it sets no parameter ({_PARAMS_FILE_SHAPE})'
    if not isinstance(data, dict):
        return (f'holds {str(data)[:40]!r} (a {type(data).__name__}), not parameters '
                f'({_PARAMS_FILE_SHAPE})')
    if not data:
        return f'is an empty mapping, so it sets no parameter ({_PARAMS_FILE_SHAPE})'
    for key, value in data.items():
        if not _holds_parameters(value):
            return (f'sets no parameter of {key!r}: it holds no `ros__parameters:` mapping '
                    f'({_PARAMS_FILE_SHAPE})')
    return ''


def check_params_files(args: Sequence[str]) -> None:
    """Refuse a `--params-file` among `args` that is valid YAML but sets no parameter.

    Raises:
        ParamsFileError: Naming the file and what is wrong with it.
    """
    for i, arg in enumerate(args[:-1]):
        if arg == '--params-file':
            reason = params_file_problem(args[i + 1])
            if reason:
                raise ParamsFileError(args[i + 1], reason)


@dataclass(frozen=True, slots=True)
class Spec:
    """One parameter: its default, what it means, and its allowed values.

    Attributes:
        name: The parameter's name.
        default: Its default (also fixes its type).
        description: What it means (shown by `ros2 param describe`).
        low: Smallest allowed value of a number (inclusive), or None.
        high: Largest allowed value of a number (inclusive), or None.
        choices: Allowed values of a string, or None for any string.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: Sequence[str] | None = None


def _descriptor(spec: Spec) -> ParameterDescriptor:
    text = spec.description
    if spec.choices is not None:
        text += f' One of: {", ".join(spec.choices)}.'
    descriptor = ParameterDescriptor(description=text)
    if isinstance(spec.default, bool) or spec.low is None:
        return descriptor
    if isinstance(spec.default, int):
        descriptor.integer_range = [
            IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    elif isinstance(spec.default, float):
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return descriptor


def declare(node: Node, specs: Sequence[Spec]) -> dict[str, Any]:
    """Declare every parameter and return their values by name.

    Raises:
        ParameterError: If a value (from YAML or the command line) is out of range, has the
            wrong type, or is not one of a string parameter's choices, or if the process was
            given a parameter file that sets nothing (`ParamsFileError`).
    """
    check_params_files(sys.argv)  # a node's own process: its ROS arguments are its argv
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            parameter = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except ParameterException as error:
            raise ParameterError(node.get_fully_qualified_name(), spec.name,
                                 _explain(spec, error)) from error
        value = parameter.value
        if spec.choices is not None and value not in spec.choices:
            raise ParameterError(node.get_fully_qualified_name(), spec.name,
                                 f'{value!r} is not one of {", ".join(spec.choices)}')
        if isinstance(value, float) and value != value:
            raise ParameterError(node.get_fully_qualified_name(), spec.name, 'is NaN')
        values[spec.name] = list(value) if isinstance(value, (list, tuple)) else value
    return values


def _explain(spec: Spec, error: ParameterException) -> str:
    text = str(error)
    if 'out of range' in text or (spec.low is not None and 'range' in text):
        return (f'value out of range [{spec.low:g}, {spec.high:g}] ({text}); '
                f'{spec.description}')
    if 'type' in type(error).__name__.lower() or 'type' in text:
        return f'expected a value of type {type(spec.default).__name__} ({text})'
    return text


def section_specs(section: str, cls: type, defaults: Mapping[str, Any],
                  source: str) -> list[Spec]:
    """Node parameters `<section>.<field>` for every field of a config dataclass.

    A field's allowed values become the parameter's range or choices (ROS ranges are
    inclusive; the class checks exclusive bounds itself and is asked after `declare`).

    Args:
        section: The configuration section (`arena`, ...), the parameters' prefix.
        cls: Its dataclass, made with `core.params.param` (the fields' descriptions become the
            parameters'; the class validates values).
        defaults: The effective values at start (config/*.yaml through `profiles`).
        source: Where the defaults come from, for the descriptions ('{key}' is replaced by
            the field's name).
    """
    info = describe(cls)
    specs = []
    for key, default in defaults.items():
        name, allowed = f'{section}.{key}', info[key].allowed
        text = f'{info[key].doc} Default: {source.format(key=key)}.'
        if isinstance(allowed, tuple) and allowed and isinstance(allowed[0], str):
            specs.append(Spec(name, default, text, choices=allowed))
        elif allowed is not None and not isinstance(default, bool):
            specs.append(Spec(name, default, text, allowed[0], allowed[1]))
        else:
            specs.append(Spec(name, default, text))
    return specs
