from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "rrc_studies"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (
            f"share/{PACKAGE}/config/sweeps",
            [str(p) for p in sorted(Path("config/sweeps").glob("*.yaml"))],
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rrcsim team",
    maintainer_email="rrcsim@example.org",
    description="The studies on the headless simulator: the model's stated facts, the Chapter 3 "
    "analysis (each joint alone, the torque loops), identification from a run or a bag, the "
    "thesis's findings reproduced and their robustness, sweeps on Dask, the swap survey and the "
    "speed figures; no ROS graph.",
    license="Apache-2.0",
)
