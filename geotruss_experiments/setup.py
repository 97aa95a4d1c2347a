"""ament_python package geotruss_experiments (built by colcon, or pip-installed editable by
scripts/setup.sh)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "geotruss_experiments"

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
    description="GeoTrussRover experiment runners: sim-in-the-loop and hardware-in-the-loop climbs",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "geotruss-sim-run = geotruss_experiments.sim_run:main",
            "geotruss-hil-run = geotruss_experiments.hil_run:main",
            "geotruss-hil-bridge-node = geotruss_experiments.hil_node:main",
            "geotruss-control-benchmark = geotruss_experiments.controller_benchmark:main",
            "geotruss-capability = geotruss_experiments.capability:main",
        ],
    },
)
