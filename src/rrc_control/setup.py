from setuptools import find_packages, setup

PACKAGE = "rrc_control"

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
    description="Drive and torque-loop theory (transfer functions, pole placement, RST designs), "
    "controller gains, the control schemes and the test cases, as plain data; no ROS.",
    license="Apache-2.0",
)
