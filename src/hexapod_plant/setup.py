from setuptools import find_packages, setup

package_name = 'hexapod_plant'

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
    description='Hydraulic Stewart platform plant: six single-rod cylinders and servo valves coupled to the platform (numba-compiled kernels), with the plant node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = hexapod_plant.plant_node:main',
            'bench = hexapod_plant.bench:main',
        ],
    },
)
