"""The interface package built into the venv matches msg_schemas/ and its types work.

Every .msg/.srv file in msg_schemas/ is discovered, so interfaces added later are covered.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCHEMAS = REPO / 'msg_schemas'
PACKAGE = 'preference_advice_interfaces'

# One non-default value per rosidl field type, so a round trip cannot pass by defaults.
SAMPLES = {
    'string': 'robot_1', 'boolean': True, 'double': -0.5, 'float': 0.25, 'octet': b'\x07',
    'int8': -3, 'int16': -3, 'int32': -3, 'int64': -3,
    'uint8': 3, 'uint16': 3, 'uint32': 3, 'uint64': 3,
}


def parse_fields(text: str) -> list[tuple[str, str]]:
    """Return (type, name) of every field in .msg text (comments and constants dropped)."""
    fields = []
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip()
        if not line or '=' in line:
            continue
        field_type, name = line.split()[:2]
        fields.append((field_type, name))
    return fields


def interface_files() -> list[Path]:
    return sorted([*SCHEMAS.glob('msg/*.msg'), *SCHEMAS.glob('srv/*.srv')])


def declared_in_cmake() -> set[str]:
    return set(re.findall(r'"((?:msg|srv)/\w+\.(?:msg|srv))"',
                          (SCHEMAS / 'CMakeLists.txt').read_text(encoding='utf-8')))


def sample_value(field_type: str):
    match = re.fullmatch(r'sequence<(\w+)(?:, \d+)?>', field_type)
    if match:
        return [SAMPLES[match.group(1)]] * 2
    match = re.fullmatch(r'(\w+)\[(\d+)\]', field_type)
    if match:
        return [SAMPLES[match.group(1)]] * int(match.group(2))
    return SAMPLES[re.sub(r'<\d+>$', '', field_type)]


def filled(cls):
    """An instance of a message class with every field set to a non-default value."""
    message = cls()
    for name, field_type in cls.get_fields_and_field_types().items():
        setattr(message, name, sample_value(field_type))
    return message


def test_every_interface_file_is_declared_in_cmakelists():
    files = {p.relative_to(SCHEMAS).as_posix() for p in interface_files()}
    assert files, 'no .msg/.srv files found in msg_schemas/'
    assert files == declared_in_cmake()


@pytest.mark.parametrize('path', interface_files(), ids=lambda p: p.name)
def test_built_type_matches_its_source(path: Path):
    module = importlib.import_module(f'{PACKAGE}.{path.parent.name}')
    cls = getattr(module, path.stem)
    text = path.read_text(encoding='utf-8')
    if path.suffix == '.srv':
        request_text, response_text = re.split(r'^---\s*$', text, maxsplit=1, flags=re.M)
        parts = [(cls.Request, request_text), (cls.Response, response_text)]
    else:
        parts = [(cls, text)]
    for part_cls, part_text in parts:
        declared = [name for _, name in parse_fields(part_text)]
        assert list(part_cls.get_fields_and_field_types()) == declared, (
            f'{path.name}: the installed type is stale; run `make venv`')


@pytest.mark.parametrize('path', interface_files(), ids=lambda p: p.name)
def test_serialization_round_trip(path: Path):
    from rclpy.serialization import deserialize_message, serialize_message

    cls = getattr(importlib.import_module(f'{PACKAGE}.{path.parent.name}'), path.stem)
    classes = [cls.Request, cls.Response] if path.suffix == '.srv' else [cls]
    for part_cls in classes:
        message = filled(part_cls)
        data = serialize_message(message)
        assert isinstance(data, bytes) and data
        back = deserialize_message(data, part_cls)
        assert back == message
        assert back != part_cls()


def test_fields_are_snake_case_and_types_camel_case():
    for path in interface_files():
        assert re.fullmatch(r'[A-Z][A-Za-z0-9]*', path.stem), path.name
        for _, name in parse_fields(path.read_text(encoding='utf-8').replace('---', '')):
            assert re.fullmatch(r'[a-z][a-z0-9_]*', name), f'{path.name}: {name}'


def test_every_field_has_a_comment():
    for path in interface_files():
        previous = ''
        for raw in path.read_text(encoding='utf-8').splitlines():
            line = raw.strip()
            if line and not line.startswith('#') and line != '---':
                assert previous.startswith('#') or '#' in line, (
                    f'{path.name}: field {line!r} has no comment')
            previous = line
