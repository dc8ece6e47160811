from setuptools import find_packages, setup

package_name = "quarter_car_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    # The MJCF model ships inside the Python package.
    package_data={package_name: ["models/*.xml"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Suspension stack maintainers",
    maintainer_email="maintainers@suspension-stack.org",
    description="Quarter-car plant: MuJoCo and 2-DOF backends, roads, plant node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant_node = quarter_car_sim.nodes.plant_node:main",
            "vehicle_plant_node = quarter_car_sim.nodes.vehicle_plant_node:main",
        ],
        # Node classes a composed graph can hold (suspension_ros.composition).
        "suspension_components": [
            "plant_node = quarter_car_sim.nodes.plant_node:PlantNode",
            "vehicle_plant_node = quarter_car_sim.nodes.vehicle_plant_node:VehiclePlantNode",
        ],
    },
)
