from setuptools import find_packages, setup

package_name = 'hexa_plant'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'hexa_plant': ['machines/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
    ],
    install_requires=['setuptools'],
    # colcon test runs pytest for a package whose test extra names it (setup.cfg [tool:pytest]: which tests)
    extras_require={'test': ['pytest']},
    zip_safe=False,
    maintainer='Hexa maintainers',
    maintainer_email='maintainers@users.noreply.hexa.example',
    description=(
        'The machine: configuration files, inverse and forward kinematics (Newton tracking and exact msolve),'
        ' error and actuator models, and the plant node.'
    ),
    license='Apache-2.0',
    license_files=['LICENSE'],
    entry_points={
        'console_scripts': ['plant = hexa_plant.plant_node:main', 'visualizer = hexa_plant.visualizer_node:main']
    },
)
