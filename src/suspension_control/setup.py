from setuptools import find_packages, setup

package_name = "suspension_control"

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
    description="Active-suspension controllers: design, runtime, recording, analysis.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node = suspension_control.nodes.controller_node:main",
            "modal_skyhook_node = suspension_control.nodes.modal_skyhook_node:main",
            "recorder = suspension_control.nodes.recorder_node:main",
            "replay = suspension_control.nodes.replay_node:main",
            "analyze = suspension_control.cli.analyze:main",
            "synthesize = suspension_control.cli.synthesize:main",
            "criterion = suspension_control.cli.criterion:main",
            "demo = suspension_control.cli.demo:main",
            "responder = suspension_control.nodes.responder:main",
            "bag = suspension_control.cli.bag:main",
            "compose = suspension_control.cli.compose:main",
            "sweep = suspension_control.cli.sweep:main",
            "foxglove_bridge = suspension_control.nodes.foxglove_bridge:main",
        ],
        # Node classes a composed graph can hold (suspension_ros.composition).
        "suspension_components": [
            "controller_node = suspension_control.nodes.controller_node:ControllerNode",
            "modal_skyhook_node = suspension_control.nodes.modal_skyhook_node:ModalSkyhookNode",
            "recorder = suspension_control.nodes.recorder_node:RecorderNode",
        ],
    },
)
