"""Reading YAML files that a user hands to the package: bounded, alias-free, one-line errors.

Every YAML file the package reads (tractor descriptions, node / replay parameter files, the
``metadata.yaml`` of a bag before rosbags opens it) goes through :func:`load_yaml_file`. PyYAML's
``safe_load`` builds no objects, but it still expands aliases (a "billion laughs" file of a few
hundred bytes grows to gigabytes), recurses once per nesting level (a file of ``[[[[...`` ends in
a ``RecursionError``) and takes integers of any size. Here:

* the file is at most ``max_bytes`` (default :data:`MAX_BYTES`) and must be UTF-8;
* anchors (``&a``) and aliases (``*a``) are refused: no configuration of this package needs them;
* nesting is at most ``max_depth`` (default :data:`MAX_DEPTH`) mappings / sequences deep;
* an integer must fit a signed 64-bit ROS parameter; a key may appear only once per mapping
  (PyYAML would silently keep the last one: a duplicated threshold would go unnoticed).

A problem raises :class:`YamlFileError` with the file, the line and what is wrong, on one line.
"""
from __future__ import annotations

import os
from pathlib import Path

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent, CollectionStartEvent, ScalarEvent
from yaml.nodes import MappingNode

from rollover_monitor.errors import RolloverMonitorError

MAX_BYTES = 1 << 20           # 1 MiB: a tractor file is 3 kB, a parameter file 5 kB
MAX_DEPTH = 32
INT64 = (-(1 << 63), (1 << 63) - 1)

__all__ = ['MAX_BYTES', 'MAX_DEPTH', 'YamlFileError', 'load_yaml_file', 'load_yaml_text']


class YamlFileError(RolloverMonitorError):
    """A YAML file cannot be read, is too large or too deep, uses aliases or is not valid YAML."""

    def __init__(self, path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f'{self.path}: {problem}')


class _Refused(yaml.YAMLError):
    def __init__(self, mark, problem):
        super().__init__(problem)
        self.mark = mark
        self.problem = problem


def _line(mark) -> str:
    return f'line {mark.line + 1}: ' if mark is not None else ''


class _BoundedComposer(Composer):
    """PyYAML's composer with the limits above (anchors, aliases, depth)."""

    max_depth = MAX_DEPTH

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, AliasEvent):
            raise _Refused(event.start_mark, f'alias *{event.anchor}: YAML anchors and aliases are not accepted')
        if isinstance(event, (ScalarEvent, CollectionStartEvent)) and event.anchor is not None:
            raise _Refused(event.start_mark, f'anchor &{event.anchor}: YAML anchors and aliases are not accepted')
        if isinstance(event, CollectionStartEvent):
            self._depth = getattr(self, '_depth', 0) + 1
            if self._depth > self.max_depth:
                raise _Refused(event.start_mark, f'nested deeper than {self.max_depth} levels')
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1
        return super().compose_node(parent, index)


class _BoundedConstructor(SafeConstructor):
    def construct_yaml_int(self, node):
        text = str(node.value).replace('_', '').lstrip('+-')
        if len(text) > 24:       # cheaper than converting a 10 000-digit literal first
            raise _Refused(node.start_mark, f'integer {node.value[:20]}... is too large')
        value = super().construct_yaml_int(node)
        if not INT64[0] <= value <= INT64[1]:
            raise _Refused(node.start_mark, f'integer {node.value} does not fit a 64-bit parameter')
        return value

    def construct_mapping(self, node, deep=False):
        if isinstance(node, MappingNode):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:
                    raise _Refused(key_node.start_mark, 'a mapping key must be a plain value') from None
                if duplicate:
                    raise _Refused(key_node.start_mark, f'key {key!r} appears twice in one mapping')
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_BoundedConstructor.add_constructor('tag:yaml.org,2002:int', _BoundedConstructor.construct_yaml_int)


class _Loader(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser, _BoundedComposer,
              _BoundedConstructor, yaml.resolver.Resolver):
    def __init__(self, stream):
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        _BoundedComposer.__init__(self)
        _BoundedConstructor.__init__(self)
        yaml.resolver.Resolver.__init__(self)


def load_yaml_text(text: str, source='<text>', *, max_depth: int = MAX_DEPTH):
    """Parse one YAML document from ``text`` with the limits of this module."""
    loader = _Loader(text)
    loader.max_depth = max_depth
    try:
        return loader.get_single_data()
    except _Refused as exc:
        raise YamlFileError(source, _line(exc.mark) + exc.problem) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or 'syntax error'
        raise YamlFileError(source, f'{_line(mark)}not valid YAML: {problem}') from None
    except yaml.YAMLError as exc:
        raise YamlFileError(source, f'not valid YAML: {str(exc).splitlines()[0] if str(exc) else exc!r}') from None
    except RecursionError:      # pragma: no cover - the depth limit comes first
        raise YamlFileError(source, 'nested too deeply') from None
    finally:
        loader.dispose()


def read_text_file(path, *, max_bytes: int = MAX_BYTES, what: str = 'YAML') -> str:
    """The UTF-8 text of a small file; :class:`YamlFileError` when missing, too large or not UTF-8."""
    path = Path(path)
    try:
        with open(path, 'rb') as fh:
            size = os.fstat(fh.fileno()).st_size
            if size > max_bytes:
                raise YamlFileError(path, f'is {size} bytes; a {what} file here is at most {max_bytes} bytes')
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise YamlFileError(path, f'cannot be read: {exc.strerror or exc}') from None
    if len(data) > max_bytes:
        raise YamlFileError(path, f'is larger than {max_bytes} bytes')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b'\n') + 1
        raise YamlFileError(path, f'is not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line} '
                                  f'(byte {exc.start})') from None


def load_yaml_file(path, *, max_bytes: int = MAX_BYTES, max_depth: int = MAX_DEPTH):
    """Parse a YAML file with the limits of this module; raises :class:`YamlFileError`."""
    return load_yaml_text(read_text_file(path, max_bytes=max_bytes), path, max_depth=max_depth)
