from setuptools import find_packages, setup

package_name = 'hexa_cam'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'hexa_cam': ['tasks/*.yaml']},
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
        'Milling tasks: path and orientation functions, YAML and G-code loaders, sampling and the actuator '
        'set-point table, and the cam node.'
    ),
    license='Apache-2.0',
    license_files=['LICENSE'],
    entry_points={'console_scripts': ['cam = hexa_cam.cam_node:main']},
)
