from setuptools import find_packages, setup

PACKAGE = "rrc_bags"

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
    description="Bags of rrcsim runs (rosbag2 as Jazzy writes it: MCAP, metadata v9): the writer, "
    "reading, the ISO score of a bag alone, recovery and plots; rosbags only, never rclpy.",
    license="Apache-2.0",
)
