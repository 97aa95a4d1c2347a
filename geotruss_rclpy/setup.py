"""ament_python package geotruss_rclpy (built by colcon, or pip-installed editable by
scripts/setup.sh)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "geotruss_rclpy"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="GeoTrussRover maintainers",
    maintainer_email="geotruss@example.com",
    description="GeoTrussRover rclpy helpers shared by every node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
