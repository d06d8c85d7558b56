from setuptools import find_packages, setup

package_name = 'manipulator_bag_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['fastdds_shm_only.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', package_name + '/fastdds_shm_only.xml']),
    ],
    install_requires=['setuptools', 'mcap', 'pyyaml'],
    zip_safe=True,
    maintainer='manipulator_kinematics maintainers',
    maintainer_email='maintainers@example.com',
    description='MCAP bag player/recorder, bag-replay pytest plugin, offline singularity report.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_play = manipulator_bag_tools.player:main',
            'bag_record = manipulator_bag_tools.recorder:main',
            'bag_report = manipulator_bag_tools.report:main',
        ],
        'pytest11': ['manipulator_bag_tools = manipulator_bag_tools.pytest_plugin'],
    },
)
