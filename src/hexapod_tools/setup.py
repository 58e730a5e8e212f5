from setuptools import find_packages, setup

package_name = 'hexapod_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hexapod maintainers',
    maintainer_email='hexapod@example.com',
    description='Analysis of the hexapod: offline simulator, run records, metrics, figures, tuning, robustness studies (Dask distributed), benchmarks; a rosbag2 (MCAP) recorder node and the report.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'foxglove_live = hexapod_tools.foxglove_live_node:main',
            'markers_node = hexapod_tools.markers_node:main',
            'recorder_node = hexapod_tools.recorder_node:main',
            'recover = hexapod_tools.recover:main',
            'report = hexapod_tools.report:main',
            'simulate = hexapod_tools.simulate:main',
            'study = hexapod_tools.study_run:main',
        ],
    },
)
