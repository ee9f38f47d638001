from setuptools import find_packages, setup

package_name = 'hexa_cnc'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'hexa_cnc': ['profiles/*.yaml']},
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
    description='CNC control: set-point interpolators, the path follower and the axis servos, and their nodes.',
    license='Apache-2.0',
    license_files=['LICENSE'],
    entry_points={
        'console_scripts': [
            'path_follower = hexa_cnc.path_follower_node:main',
            'servo = hexa_cnc.servo_node:main',
            'linuxcnc_bridge = hexa_cnc.linuxcnc_bridge_node:main',
        ]
    },
)
