"""Packaging of tdcr_softening.

One file for both builds: colcon builds it as an ament_python package on a ROS 2 distribution
(scripts go to lib/tdcr_softening via setup.cfg, so ``ros2 run tdcr_softening ...`` finds
them), and pip installs it into a plain venv. Nothing here imports ament or ROS, so pip needs
only setuptools. Name, version, description, maintainer and licence come from package.xml.
"""

import os
from xml.etree import ElementTree

from setuptools import find_packages, setup

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_XML = ElementTree.parse(os.path.join(HERE, 'package.xml')).getroot()
PACKAGE = PACKAGE_XML.findtext('name')
MAINTAINER = PACKAGE_XML.find('maintainer')


def share_tree(*directories):
    """``data_files`` entries installing each existing directory under share/<pkg>/."""
    entries = []
    for top in directories:
        for root, dirs, files in os.walk(os.path.join(HERE, top)):
            dirs[:] = sorted(d for d in dirs if d != '__pycache__')
            rel_root = os.path.relpath(root, HERE)
            rel_files = sorted(
                os.path.join(rel_root, f) for f in files if not f.endswith(('.pyc', '~'))
            )
            if rel_files:
                entries.append((os.path.join('share', PACKAGE, rel_root), rel_files))
    return entries


setup(
    name=PACKAGE,
    version=PACKAGE_XML.findtext('version'),
    description=' '.join(PACKAGE_XML.findtext('description').split()),
    maintainer=MAINTAINER.text.strip(),
    maintainer_email=MAINTAINER.get('email'),
    license=PACKAGE_XML.findtext('license'),
    python_requires='>=3.10',
    packages=find_packages(exclude=['test', 'test.*', 'tests', 'tests.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [os.path.join('resource', PACKAGE)]),
        (os.path.join('share', PACKAGE), ['package.xml']),
        *share_tree('config', 'launch'),
    ],
    install_requires=['tdcr_model', 'tdcr_driver', 'numpy', 'scipy', 'pyyaml', 'rosbags',
                      'matplotlib'],
    zip_safe=True,
    entry_points={
        'console_scripts': [
            'tdcr_record = tdcr_softening.nodes.recorder_node:main',
            'tdcr_replay = tdcr_softening.nodes.replay_node:main',
            'softening_node = tdcr_softening.nodes.softening_node:main',
            'tdcr = tdcr_softening.cli.tdcr:main',
            'tdcr_rig = tdcr_softening.cli.rig:main',
            'tdcr_analyze = tdcr_softening.cli.analyze:main',
            'tdcr_experiment = tdcr_softening.cli.experiment:main',
        ],
    },
)
