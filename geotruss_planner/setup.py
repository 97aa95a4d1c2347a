"""ament_python package geotruss_planner (built by colcon, or pip-installed editable by
scripts/setup.sh)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "geotruss_planner"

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
    description="GeoTrussRover step planner, truss model, launcher and shared helpers",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "geotruss-feasibility = geotruss_planner.feasibility:main",
            "geotruss-plan-figures = geotruss_planner.figures:main",
            "geotruss-planner-node = geotruss_planner.planner_node:main",
            "geotruss-plan = geotruss_planner.plan_cli:main",
        ],
    },
)
