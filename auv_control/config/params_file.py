"""The check of a ROS params file before rcl reads it: its shape (node names down to
``ros__parameters``) and its values' kinds, each fault one ConfigError line naming the file."""
from __future__ import annotations

from pathlib import Path

from auv_control.config.paths import yaml_error_line
from auv_control.errors import ConfigError


def check_params_file(path: str) -> None:
    """Raise ConfigError (one line, naming the file) unless ``path`` is a readable ROS params
    file: a YAML mapping of node names (``/**``, namespaces) down to ``ros__parameters``
    mappings. rcl would otherwise fail in rclpy.init with a multi-line error."""
    import yaml
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f'{path}: params file not found')
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as err:
        raise ConfigError(f'{path}: params file not readable ({err.strerror})') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{path}: params file is not valid YAML ({yaml_error_line(err)})') from None

    def walk(node, where: str) -> int:
        if not isinstance(node, dict) or not node:
            at = f"key '{where.rstrip('.')}'" if where else 'the top level'
            raise ConfigError(f'{path}: params file: {at} must be a non-empty mapping '
                              'of node names down to ros__parameters')
        found = 0
        for key, value in node.items():
            if key == 'ros__parameters':
                if not isinstance(value, dict):
                    raise ConfigError(f'{path}: params file: {where}ros__parameters must be a mapping')
                _check_values(path, value, where + 'ros__parameters.')
                found += 1
            else:
                found += walk(value, f'{where}{key}.')
        return found

    walk(data, '')


def _check_values(path: str, values: dict, where: str) -> None:
    for key, v in values.items():
        if isinstance(v, dict):
            _check_values(path, v, f'{where}{key}.')
        elif isinstance(v, list):
            kinds = {bool if isinstance(x, bool) else float if isinstance(x, (int, float)) else type(x) for x in v}
            if not v or len(kinds) > 1 or not kinds <= {bool, float, str}:
                raise ConfigError(f'{path}: params file: {where}{key}={v!r} must be a non-empty list of '
                                  'numbers, booleans or strings (one kind)')
        elif v is None:
            raise ConfigError(f'{path}: params file: {where}{key} has no value')
