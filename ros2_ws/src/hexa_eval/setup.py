from glob import glob

from setuptools import find_packages, setup

package_name = 'hexa_eval'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'hexa_eval.calibration': ['campaigns/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
        # ros2 launch hexa_eval hexa.launch.yaml, and its nodes' parameter files (generated from the
        # node plan by `make docs`: hexa_eval.graph.launch_file)
        ('share/' + package_name + '/launch', ['launch/hexa.launch.yaml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
    ],
    install_requires=['setuptools'],
    # colcon test runs pytest for a package whose test extra names it (setup.cfg [tool:pytest]: which tests)
    extras_require={'test': ['pytest']},
    zip_safe=False,
    maintainer='Hexa maintainers',
    maintainer_email='maintainers@users.noreply.hexa.example',
    description=(
        'Measurement and experiments: surface-finish metrics, the in-process simulator, the node graph '
        'launcher, recorder and bag analysis, sweeps and reports, and the hexa command.'
    ),
    license='Apache-2.0',
    license_files=['LICENSE'],
    entry_points={
        'console_scripts': [
            'evaluator = hexa_eval.nodes.evaluator_node:main',
            'recorder = hexa_eval.nodes.recorder_node:main',
            'hexa = hexa_eval.cli.main:main',
        ]
    },
)
