from setuptools import find_packages, setup

package_name = 'hexapod_bringup'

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
    description='Bring-up of the hexapod node graph: the node set, their arguments and start gates as data, and the process runner (graph).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'graph = hexapod_bringup.graph:main',
        ],
    },
)
