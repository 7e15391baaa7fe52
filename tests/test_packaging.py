"""Packaging checks of every ROS 2 package under src/.

The same package.xml must satisfy catkin-pkg (what colcon, rosdep and bloom read) and the pip
install into the venv (what scripts/setup_venv.sh does), so both views are checked here:
the source tree (package.xml, setup.cfg, resource marker) and the installed distribution
(version, console scripts, share/ files, declared Python dependencies).
"""

import configparser
import sys
from importlib import metadata
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'

# Package directory -> build type. Every directory in src/ with a package.xml must be listed.
PACKAGES = {
    'tdcr_model': 'ament_python',
    'tdcr_driver': 'ament_python',
    'tdcr_softening': 'ament_python',
    'tdcr_msgs_py': 'ament_cmake',
}
AMENT_PYTHON = [name for name, build_type in PACKAGES.items() if build_type == 'ament_python']

# rosdep keys of Python dependencies -> the pip names that setup.py's install_requires uses.
ROSDEP_TO_PIP = {
    'python3-numpy': 'numpy',
    'python3-scipy': 'scipy',
    'python3-numba': 'numba',
    'python3-matplotlib': 'matplotlib',
    'python3-serial': 'pyserial',
    'python3-yaml': 'pyyaml',
}

MAINTAINER_EMAIL = 'tdcr-maintainers@example.com'
LICENSE = 'Apache-2.0'


def _manifest(name):
    warnings = []
    package = parse_package(str(SRC / name), warnings=warnings)
    return package, warnings


def _requirement_names(dist):
    names = set()
    for requirement in dist.requires or []:
        head = requirement.split(';')[0]
        for sep in '<>=!~[ (':
            head = head.split(sep)[0]
        names.add(head.strip().lower().replace('_', '-'))
    return names


def test_every_package_in_src_is_checked():
    found = {p.parent.name for p in SRC.glob('*/package.xml')}
    assert found == set(PACKAGES), 'update PACKAGES in tests/test_packaging.py'


@pytest.mark.parametrize('name', sorted(PACKAGES))
def test_package_xml_is_valid_format_3(name):
    package, warnings = _manifest(name)
    assert package.package_format == 3
    assert package.name == name, 'package name must match its directory'
    assert package.get_build_type() == PACKAGES[name]
    assert warnings == []
    package.validate()  # raises InvalidPackage (e.g. a malformed maintainer e-mail)
    assert [m.email for m in package.maintainers] == [MAINTAINER_EMAIL]
    assert [str(lic) for lic in package.licenses] == [LICENSE]
    assert ' '.join(package.description.split()), 'package.xml needs a real description'


def test_all_packages_share_one_version():
    versions = {name: _manifest(name)[0].version for name in PACKAGES}
    assert len(set(versions.values())) == 1, versions


@pytest.mark.parametrize('name', AMENT_PYTHON)
def test_ament_python_layout(name):
    pkg_dir = SRC / name
    assert (pkg_dir / 'resource' / name).is_file(), 'ament index marker resource/<pkg> missing'
    assert (pkg_dir / name / '__init__.py').is_file()
    assert (pkg_dir / 'setup.py').is_file()
    cfg = configparser.ConfigParser()
    assert cfg.read(pkg_dir / 'setup.cfg')
    # Scripts must land in lib/<pkg> so that `ros2 run <pkg> <script>` finds them.
    assert cfg.get('develop', 'script_dir') == f'$base/lib/{name}'
    assert cfg.get('install', 'install_scripts') == f'$base/lib/{name}'


@pytest.mark.parametrize('name', sorted(PACKAGES))
def test_installed_distribution_matches_package_xml(name):
    package, _ = _manifest(name)
    dist = metadata.distribution(name)
    assert dist.version == package.version, 'venv is stale: run scripts/setup_venv.sh'
    prefix = Path(sys.prefix)
    assert (prefix / 'share' / name / 'package.xml').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / name).is_file()
    installed = (prefix / 'share' / name / 'package.xml').read_text()
    assert installed == (SRC / name / 'package.xml').read_text(), 'venv is stale'


@pytest.mark.parametrize('name', AMENT_PYTHON)
def test_python_dependencies_declared_for_both_builds(name):
    """Each python3-* exec_depend (colcon/rosdep) has its pip name in install_requires."""
    package, _ = _manifest(name)
    requires = _requirement_names(metadata.distribution(name))
    rosdep_keys = {d.name for d in package.exec_depends if d.name.startswith('python3-')}
    unknown = rosdep_keys - set(ROSDEP_TO_PIP)
    assert not unknown, f'add {unknown} to ROSDEP_TO_PIP'
    missing = {ROSDEP_TO_PIP[k] for k in rosdep_keys} - requires
    assert not missing, f'{name}: install_requires lacks {missing}'
    # Pure-Python workspace packages: an exec_depend on one needs install_requires too.
    for dep in package.exec_depends:
        if PACKAGES.get(dep.name) == 'ament_python':
            assert dep.name.replace('_', '-') in requires


def _console_scripts():
    for name in AMENT_PYTHON:
        for ep in metadata.distribution(name).entry_points:
            if ep.group == 'console_scripts':
                yield pytest.param(ep, id=f'{name}:{ep.name}')


def test_tdcr_model_declares_its_cli_and_node():
    eps = metadata.distribution('tdcr_model').entry_points
    assert sorted((ep.name, ep.value) for ep in eps if ep.group == 'console_scripts') == [
        ('model_node', 'tdcr_model.nodes.model_node:main'),
        ('tdcr-model', 'tdcr_model.cli:main'),
    ]


@pytest.mark.parametrize('entry_point', list(_console_scripts()))
def test_console_script_resolves(entry_point):
    target = entry_point.load()  # imports the module and looks up the function
    assert callable(target)
    assert (Path(sys.prefix) / 'bin' / entry_point.name).is_file()
