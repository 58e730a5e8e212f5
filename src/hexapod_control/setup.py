from setuptools import find_packages, setup

package_name = 'hexapod_control'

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
    description='NCFS, NCFO and PID leg controllers with adaptation (numba-compiled kernels) and the 500 Hz controller node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller_node = hexapod_control.controller_node:main',
        ],
    },
)
