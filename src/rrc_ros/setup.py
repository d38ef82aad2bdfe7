from setuptools import find_packages, setup

PACKAGE = "rrc_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["fastdds_localhost.xml"]},  # ros_main.FASTDDS_PROFILE
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,  # ros_main hands the profile's path to Fast DDS
    maintainer="rrcsim team",
    maintainer_email="rrcsim@example.org",
    description="The rclpy helpers every rrcsim node shares: process start and shutdown, "
    "executors, QoS profiles, parameter tables, message conversions, real-time scheduling.",
    license="Apache-2.0",
)
