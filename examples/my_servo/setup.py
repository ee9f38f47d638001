from setuptools import find_packages, setup

package_name = 'my_servo'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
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
    description='An example hexa servo (PID with velocity feed-forward) on the hexa node SDK.',
    license='Apache-2.0',
    license_files=['LICENSE'],
    entry_points={
        # `ros2 run my_servo my_servo`, and what `hexa run --replace servo=my_servo/my_servo` starts
        'console_scripts': ['my_servo = my_servo.my_servo:main'],
        # the node class, for `hexa run --composed` (all nodes in one process)
        'hexa_nodes': ['my_servo = my_servo.my_servo:MyServo'],
    },
)
