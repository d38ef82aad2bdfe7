from setuptools import find_packages, setup

PACKAGE = "rrc_ros"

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
    description="The rclpy helpers every rrcsim node shares: process start and shutdown, "
    "executors, QoS profiles, parameter tables, message conversions, real-time scheduling.",
    license="Apache-2.0",
)
