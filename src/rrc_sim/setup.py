from setuptools import find_packages, setup

PACKAGE = "rrc_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rrcsim team",
    maintainer_email="rrcsim@example.org",
    description="The headless simulator: one scheme's closed loop tick by tick, lanes (K closed "
    "loops in one process), a scored ISO 9283 run and the test cases' set-up; no ROS.",
    license="Apache-2.0",
)
