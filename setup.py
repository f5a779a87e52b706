"""ament_python package `preference_advice_ros`."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'preference_advice_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools', 'numpy', 'pyyaml'],
    zip_safe=True,
    maintainer='preference_advice_ros developers',
    maintainer_email='preference-advice-ros@example.com',
    description='A ROS 2 robot team learning foraging with the Preference Advice mechanism.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'preference-advice = preference_advice_ros.cli:main',
            'robot_node = preference_advice_ros.nodes.robot_node:main',
            'world_node = preference_advice_ros.nodes.world_node:main',
            'coordinator_node = preference_advice_ros.nodes.coordinator_node:main',
            'monitor_node = preference_advice_ros.nodes.monitor:main',
        ],
    },
)
