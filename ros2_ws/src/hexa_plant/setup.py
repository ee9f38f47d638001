from setuptools import find_packages, setup

package_name = 'hexa_plant'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'hexa_plant': ['machines/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='hexa developers',
    maintainer_email='hexa@example.com',
    description=(
        'The machine: configuration files, inverse and forward kinematics (Newton tracking and exact msolve),'
        ' error and actuator models, and the plant node.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['plant = hexa_plant.plant_node:main', 'visualizer = hexa_plant.visualizer_node:main']
    },
)
