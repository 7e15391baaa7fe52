"""pip build of the tdcr_msgs_py interface package against the ROS 2 Jazzy wheels from PyPI.

colcon on a ROS 2 distribution ignores this file and builds CMakeLists.txt (ament_cmake +
rosidl_generate_interfaces). pip uses this file (with pyproject.toml): it reads package.xml,
runs the rosidl generators (C, C typesupport, Fast DDS C typesupport, introspection C, Python)
from the ros-jazzy-rosidl-* wheels and compiles their sources as setuptools extensions. The
wheel it produces holds ``<pkg>/msg/*.py``, ``<pkg>/lib<pkg>__*.so`` and
``<pkg>/<pkg>_s__rosidl_typesupport_*.so`` plus the ament index markers.

Adapted from the reference recipe in the project notes (rosidl-pip-build). Pitfalls handled:
``.msg`` -> ``.idl`` needs catkin-pkg; every plain library gets ``-Wl,-soname,lib<pkg>__X.so``;
the link uses ``-Wl,--no-as-needed`` so the per-middleware typesupport libraries load; the
generator classes are called directly because ``rosidl generate -t ...`` trips on duplicate
entry points in these wheels.
"""

import glob
import os
import pathlib
import shutil
import sysconfig

import numpy
import rosidl_generator_c
from catkin_pkg.package import parse_package
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = pathlib.Path(__file__).parent.resolve()
PKGXML = parse_package(str(HERE))
PKG = PKGXML.name
# Prefix that holds the ros-* wheels' data files (the venv, or pip's build-isolation overlay):
# <prefix>/lib/pythonX.Y/site-packages/rosidl_generator_c/__init__.py
PREFIX = pathlib.Path(rosidl_generator_c.__file__).resolve().parents[4]
INC, LIB, SHARE = PREFIX / 'include', PREFIX / 'lib', PREFIX / 'share'
BUILD = HERE / 'build'
GEN = BUILD / 'gen'
INCG = BUILD / 'inc'
STAGE = BUILD / 'pkg'
os.environ['AMENT_PREFIX_PATH'] = str(PREFIX)

# ROS 2 distribution whose wheels the run-time requirements name (ros-<distro>-<pkg>).
ROS_DISTRO_WHEELS = 'jazzy'


def is_interface_package(name):
    """Whether ``name`` is an installed interface package (ament index rosidl_interfaces)."""
    return (SHARE / 'ament_index' / 'resource_index' / 'rosidl_interfaces' / name).exists()


def interface_closure(names):
    """Transitive closure of interface-package dependencies (from their installed package.xml)."""
    out, todo = [], list(names)
    while todo:
        name = todo.pop(0)
        if name in out or not is_interface_package(name):
            continue
        out.append(name)
        dep_xml = parse_package(str(SHARE / name))
        todo += [
            d.name for d in dep_xml.build_depends + dep_xml.exec_depends
            + dep_xml.build_export_depends
        ]
    return out


DIRECT = [
    d.name for d in PKGXML.build_depends + PKGXML.exec_depends + PKGXML.build_export_depends
]
IFILES = sorted(
    str(p.relative_to(HERE))
    for ext in ('msg', 'srv', 'action')
    for p in HERE.glob(f'{ext}/*.{ext}')
)
HAS_SRV = any(f.endswith(('.srv', '.action')) for f in IFILES)
HAS_ACTION = any(f.endswith('.action') for f in IFILES)
DEPS = interface_closure(
    DIRECT
    + (['service_msgs'] if HAS_SRV else [])
    + (['action_msgs', 'unique_identifier_msgs'] if HAS_ACTION else [])
)


def generate():
    """Run the rosidl generators into build/gen and stage the Python package in build/pkg."""
    from rosidl_generator_c.cli import GenerateC
    from rosidl_generator_py.cli import GeneratePython
    from rosidl_typesupport_c.cli import GenerateCTypesupport
    from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
    from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport

    shutil.rmtree(GEN, ignore_errors=True)
    shutil.rmtree(STAGE, ignore_errors=True)
    files = [f'{HERE}:{f}' for f in IFILES]
    generators = [
        ('c', GenerateC('c')),
        ('tsc', GenerateCTypesupport('c')),
        ('fastrtps_c', GenerateFastRTPSCTypesupport('fastrtps_c')),
        ('introspection_c', GenerateIntrospectionCTypesupport('introspection_c')),
        ('py', GeneratePython('py')),
    ]
    for name, generator in generators:
        generator.generate(PKG, files, [str(SHARE)], GEN / name)
    for name in ['c', 'fastrtps_c', 'introspection_c']:  # <root>/<pkg>/msg/... include layout
        (INCG / name).mkdir(parents=True, exist_ok=True)
        if not (INCG / name / PKG).exists():
            (INCG / name / PKG).symlink_to(GEN / name)
    for sub in ['msg', 'srv', 'action']:
        if (GEN / 'py' / sub).exists():
            shutil.copytree(
                GEN / 'py' / sub, STAGE / PKG / sub, ignore=shutil.ignore_patterns('*.c')
            )
    (STAGE / PKG / '__init__.py').touch()
    # Ship the interface definitions so tools (ros2 interface, rosbags) can find them.
    for f in IFILES:
        dst = STAGE / PKG / '_share' / f
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(HERE / f, dst)


generate()

BASE = [
    'rosidl_runtime_c', 'rosidl_typesupport_interface', 'rosidl_typesupport_c',
    'rosidl_typesupport_introspection_c', 'rosidl_typesupport_fastrtps_c',
    'rosidl_typesupport_fastrtps_cpp', 'rosidl_runtime_cpp', 'rosidl_dynamic_typesupport',
    'rcutils', 'rmw', 'fastcdr', 'rcpputils',
]
C_INC = [str(INCG / 'c')] + [str(INC / d) for d in DEPS + BASE] + [str(INC)]
PY_INC = [sysconfig.get_paths()['include'], numpy.get_include()]
# Own directory first, then <prefix>/lib where the ros-* wheels put their shared libraries.
RPATH = ['$ORIGIN', '$ORIGIN/../../..']
DEFINES = [('ROS_PACKAGE_NAME', f'"{PKG}"')]


def generated(pattern):
    return sorted(glob.glob(str(GEN / pattern), recursive=True))


def dep_libs(suffix):
    return [f'{d}__{suffix}' for d in DEPS]


def shared_lib(name, sources, include_dirs, libraries, macros=()):
    return Extension(
        f'{PKG}.lib{PKG}__{name}',
        sources=sources,
        include_dirs=include_dirs,
        library_dirs=[str(LIB)],
        libraries=libraries,
        runtime_library_dirs=RPATH,
        define_macros=DEFINES + list(macros),
        extra_link_args=[f'-Wl,-soname,lib{PKG}__{name}.so'],
        language='c++' if any(s.endswith('.cpp') for s in sources) else 'c',
    )


EXTENSIONS = [
    shared_lib(
        'rosidl_generator_c', generated('c/**/detail/*.c'), C_INC,
        [*dep_libs('rosidl_generator_c'), 'rosidl_runtime_c', 'rcutils'],
        [(f'ROSIDL_GENERATOR_C_BUILDING_DLL_{PKG}', None)],
    ),
    shared_lib(
        'rosidl_typesupport_introspection_c', generated('introspection_c/**/*.c'),
        [str(INCG / 'introspection_c'), *C_INC],
        [f'{PKG}__rosidl_generator_c', *dep_libs('rosidl_typesupport_introspection_c'),
         'rosidl_typesupport_introspection_c', 'rosidl_runtime_c', 'rcutils'],
        [(f'ROSIDL_TYPESUPPORT_INTROSPECTION_C_BUILDING_DLL_{PKG}', None)],
    ),
    shared_lib(
        'rosidl_typesupport_fastrtps_c', generated('fastrtps_c/**/*.cpp'),
        [str(INCG / 'fastrtps_c'), *C_INC],
        [f'{PKG}__rosidl_generator_c', *dep_libs('rosidl_typesupport_fastrtps_c'),
         'rosidl_typesupport_fastrtps_c', 'rosidl_typesupport_fastrtps_cpp', 'rmw',
         'rosidl_dynamic_typesupport', 'fastcdr', 'rosidl_runtime_c', 'rcutils'],
        [('FASTCDR_DYN_LINK', None), (f'ROSIDL_TYPESUPPORT_FASTRTPS_C_BUILDING_DLL_{PKG}', None)],
    ),
    shared_lib(
        'rosidl_typesupport_c', generated('tsc/**/*.cpp'), C_INC,
        [f'{PKG}__rosidl_generator_c', *dep_libs('rosidl_typesupport_c'),
         'rosidl_typesupport_c', 'rosidl_runtime_c', 'rcutils'],
        [(f'ROSIDL_GENERATOR_C_BUILDING_DLL_{PKG}', None)],
    ),
    shared_lib(
        'rosidl_generator_py', generated('py/**/_*_s.c'), C_INC + PY_INC,
        [f'{PKG}__rosidl_generator_c', f'{PKG}__rosidl_typesupport_c',
         *dep_libs('rosidl_generator_py'), *dep_libs('rosidl_generator_c'),
         *dep_libs('rosidl_typesupport_c'), 'rosidl_runtime_c', 'rcutils'],
    ),
]
for ts in ['rosidl_typesupport_c', 'rosidl_typesupport_fastrtps_c',
           'rosidl_typesupport_introspection_c']:
    EXTENSIONS.append(Extension(
        f'{PKG}.{PKG}_s__{ts}',
        sources=[str(GEN / 'py' / f'_{PKG}_s.ep.{ts}.c')],
        include_dirs=C_INC + PY_INC,
        library_dirs=[str(LIB)],
        runtime_library_dirs=RPATH,
        define_macros=DEFINES,
        libraries=[f'{PKG}__rosidl_generator_py', f'{PKG}__{ts}', f'{PKG}__rosidl_generator_c',
                   f'{PKG}__rosidl_typesupport_fastrtps_c',
                   f'{PKG}__rosidl_typesupport_introspection_c', 'rosidl_runtime_c', 'rcutils'],
    ))


class BuildExt(build_ext):
    """Plain shared libraries keep exact ``libFOO.so`` names and link with --no-as-needed."""

    def get_ext_filename(self, fullname):
        base = fullname.split('.')[-1]
        if base.startswith('lib'):
            return os.path.join(*fullname.split('.')[:-1], base + '.so')
        return super().get_ext_filename(fullname)

    def get_export_symbols(self, ext):
        return ext.export_symbols

    def build_extensions(self):
        out = os.path.join(self.build_lib, PKG)
        os.makedirs(out, exist_ok=True)
        for ext in self.extensions:
            ext.library_dirs = [out, *ext.library_dirs]
        # Every -l becomes NEEDED, so the per-rmw typesupport libraries are preloaded and the
        # typesupport_c dispatcher's dlopen("lib<pkg>__rosidl_typesupport_fastrtps_c.so")
        # resolves by soname.
        self.compiler.linker_so = [*self.compiler.linker_so, '-Wl,--no-as-needed']
        super().build_extensions()


SUBPACKAGES = [PKG] + [
    f'{PKG}.{d.name}' for d in sorted((STAGE / PKG).iterdir()) if d.is_dir() and d.name != '_share'
]
SHARE_FILES = [
    (f'share/{PKG}/{os.path.dirname(f)}', [str((STAGE / PKG / '_share' / f).relative_to(HERE))])
    for f in IFILES
]
INDEX = BUILD / 'ament_index_marker'
INDEX.mkdir(parents=True, exist_ok=True)
(INDEX / PKG).write_text('')
MARKER = str((INDEX / PKG).relative_to(HERE))

setup(
    name=PKG.replace('_', '-'),
    version=PKGXML.version,
    description=' '.join(PKGXML.description.split()),
    maintainer=PKGXML.maintainers[0].name,
    maintainer_email=PKGXML.maintainers[0].email,
    license=PKGXML.licenses[0],
    packages=SUBPACKAGES,
    package_dir={'': 'build/pkg'},
    ext_modules=EXTENSIONS,
    cmdclass={'build_ext': BuildExt},
    data_files=[
        *SHARE_FILES,
        ('share/ament_index/resource_index/packages', [MARKER]),
        ('share/ament_index/resource_index/rosidl_interfaces', [MARKER]),
        (f'share/{PKG}', ['package.xml']),
    ],
    install_requires=[f'ros-{ROS_DISTRO_WHEELS}-rosidl-default-runtime'] + [
        f"ros-{ROS_DISTRO_WHEELS}-{d.replace('_', '-')}" for d in DIRECT
        if is_interface_package(d)
    ],
    zip_safe=False,
)
