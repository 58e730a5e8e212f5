import glob

from setuptools import find_packages, setup

package_name = 'hexapod_kinematics'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The repo's config/ is the single source; installed under this base package's
        # share/ for an installed workspace (hexapod_kinematics.config.config_dir).
        ('share/' + package_name + '/config', sorted(glob.glob('../../config/*.yaml'))
         + ['../../config/fastdds_localhost.xml']),
        ('share/' + package_name + '/config/scenarios', sorted(glob.glob('../../config/scenarios/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hexapod maintainers',
    maintainer_email='hexapod@example.com',
    description='Stewart platform kinematics, rigid-body dynamics and reference trajectories (numba-compiled kernels), with the trajectory and kinematics nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'trajectory_node = hexapod_kinematics.trajectory_node:main',
            'kinematics_node = hexapod_kinematics.kinematics_node:main',
            'kinematics_demo = hexapod_kinematics.demo:main',
            'bench = hexapod_kinematics.bench:main',
        ],
    },
)
