"""setuptools shim for colcon's ament_python build; the project itself is pyproject.toml.

colcon installs the ament index marker, package.xml and the launch file from here;
everything else (the package, its data, the ``vinum`` console script) comes from
pyproject.toml.
"""

from setuptools import setup

setup(
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/vinum_bt"]),
        ("share/vinum_bt", ["package.xml"]),
        ("share/vinum_bt/launch", ["launch/vinum.launch.py"]),
    ],
)
