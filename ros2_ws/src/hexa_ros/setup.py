from setuptools import find_packages, setup

package_name = 'hexa_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'hexa_ros': ['config/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
        ('share/' + package_name + '/config', ['hexa_ros/config/fastdds_loopback.xml']),
    ],
    install_requires=['setuptools'],
    # colcon test runs pytest for a package whose test extra names it (setup.cfg [tool:pytest]: which tests)
    extras_require={'test': ['pytest']},
    zip_safe=False,
    maintainer='Hexa maintainers',
    maintainer_email='maintainers@users.noreply.hexa.example',
    description=(
        'ROS 2 glue every hexa node shares: loopback-only DDS environment, QoS, parameters, lock-step '
        'barrier, conversions.'
    ),
    license='Apache-2.0',
    license_files=['LICENSE'],
    entry_points={'console_scripts': []},
)
