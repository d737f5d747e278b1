"""Where the package's config/ lives: source tree, install prefix, or the ament index."""
from __future__ import annotations

from pathlib import Path

from auv_control.errors import ConfigError


def config_dir() -> Path:
    """config/ of this package (source checkout, colcon/pip install prefix, or ament index)."""
    here = Path(__file__).resolve().parents[1]  # the auv_control package
    src = here.parent / 'config'
    if (here.parent / 'package.xml').is_file() and src.is_dir():
        return src
    if len(here.parents) > 3:
        prefix = here.parents[3]  # <prefix>/lib/pythonX.Y/site-packages/auv_control
        installed = prefix / 'share' / 'auv_control' / 'config'
        if installed.is_dir():
            return installed
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('auv_control')) / 'config'
    except Exception:  # noqa: BLE001 (no ament index, or not registered)
        raise ConfigError(f'cannot find the auv_control config/ directory (looked beside {here})') from None


def load_config_file(name_or_path, kind: str, what: str):
    """Parse config/<kind>/NAME.yaml (or a path) -> (mapping, path); one clear ConfigError otherwise."""
    import yaml
    path = Path(name_or_path)
    if path.suffix not in ('.yaml', '.yml'):
        path = config_dir() / kind / f'{name_or_path}.yaml'
    if not path.is_file():
        raise ConfigError(f'{path}: {what} not found')
    try:
        return yaml.safe_load(path.read_text()), path
    except OSError as err:
        raise ConfigError(f'{path}: {what} not readable ({err.strerror})') from None
    except UnicodeDecodeError:
        raise ConfigError(f'{path}: {what} is not UTF-8 text') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{path}: {what} is not valid YAML ({yaml_error_line(err)})') from None


def yaml_error_line(err: Exception) -> str:
    """A PyYAML error as one line: the problem and where it is."""
    problem = getattr(err, 'problem', None) or (str(err).splitlines() or ['unknown error'])[0]
    mark = getattr(err, 'problem_mark', None)
    return f'{problem} at line {mark.line + 1}, column {mark.column + 1}' if mark else problem
