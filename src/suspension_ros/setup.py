from setuptools import find_packages, setup

package_name = "suspension_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Suspension stack maintainers",
    maintainer_email="maintainers@suspension-stack.org",
    description="The ROS side every node of the stack shares: node runner, parameter tables, QoS.",
    license="Apache-2.0",
)
