"""The layout of a run log: its channels (topic, message type, latched or not) and its metadata records."""

from __future__ import annotations

from dataclasses import dataclass

LOG_FORMAT_VERSION = "1"
RUN_METADATA = "soma_run"  # written at the start: mission, start_ns, clock_start, format_version, tool
OUTCOME_METADATA = "soma_outcome"  # written at the end: outcome, detail, duration, end_ns
RECOVERED_METADATA = "soma_recovered"  # written by `soma logs recover`: source, messages, stopped_by


@dataclass(frozen=True, slots=True)
class Topic:
    """One channel: its ROS 2 topic, its message type (`pkg/Type`) and whether late subscribers get it."""

    name: str
    type: str
    latched: bool = False
    doc: str = ""


JOINT_STATES = Topic("/joint_states", "sensor_msgs/JointState", doc="arm joint positions (rad), velocities")
TF = Topic("/tf", "tf2_msgs/TFMessage", doc="moving frames: robot links, TCP, camera, pieces")
TF_STATIC = Topic("/tf_static", "tf2_msgs/TFMessage", latched=True, doc="fixed frames: table, fixture")
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/String", latched=True, doc="the URDF")
COLOR_COMPRESSED = Topic(
    "/camera/color/image_raw/compressed", "sensor_msgs/CompressedImage", doc="wrist camera colour (JPEG/PNG)"
)
COLOR_RAW = Topic("/camera/color/image_raw", "sensor_msgs/Image", doc="wrist camera colour (raw rgb8)")
DEPTH_RAW = Topic("/camera/depth/image_raw", "sensor_msgs/Image", doc="aligned depth (16UC1, mm)")
CAMERA_INFO = Topic("/camera/color/camera_info", "sensor_msgs/CameraInfo", doc="intrinsics")
MAP = Topic("/map", "sensor_msgs/PointCloud2", doc="registered point-cloud map (x, y, z float32)")
ASSEMBLY_MARKERS = Topic(
    "/assembly/markers", "visualization_msgs/MarkerArray", doc="one cube per placed cell, coloured by piece"
)
ROSOUT = Topic("/rosout", "rcl_interfaces/Log", doc="console messages")
TREE_STRUCTURE = Topic("/soma/tree/structure", "soma_msgs/TreeStructure", latched=True, doc="tree, once")
NODE_STATUS = Topic("/soma/tree/status", "soma_msgs/NodeStatus", doc="every node status change")
TICK = Topic("/soma/tree/tick", "soma_msgs/Tick", doc="every root tick and its result")
WORLD = Topic("/soma/world", "soma_msgs/WorldSnapshot", doc="world-model snapshot, on change")
PLACEMENT = Topic("/soma/placement", "soma_msgs/Placement", doc="placements chosen, Q-values, mask size")
GRASP_PLAN = Topic("/soma/grasp_plan", "soma_msgs/GraspPlan", doc="grasp and regrasp plans")
FAULT = Topic("/soma/fault", "soma_msgs/Fault", doc="injected faults")
FAILURE = Topic("/soma/failure", "soma_msgs/Failure", doc="failures with their taxonomy category")
RUN = Topic("/soma/run", "soma_msgs/RunInfo", latched=True, doc="mission, start and outcome")

ALL_TOPICS: tuple[Topic, ...] = (
    JOINT_STATES, TF, TF_STATIC, ROBOT_DESCRIPTION, COLOR_COMPRESSED, COLOR_RAW, DEPTH_RAW, CAMERA_INFO, MAP,
    ASSEMBLY_MARKERS, ROSOUT, TREE_STRUCTURE, NODE_STATUS, TICK, WORLD, PLACEMENT, GRASP_PLAN, FAULT, FAILURE,
    RUN,
)

# rosbag2 reads a channel's QoS from this metadata key; transient-local durability is how ROS 2 latches.
_QOS_KEY = "offered_qos_profiles"
_QOS_TEMPLATE = (
    "- history: {history}\n  depth: {depth}\n  reliability: 1\n  durability: {durability}\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n"
)


def channel_metadata(topic: Topic) -> dict[str, str]:
    """MCAP channel metadata for rosbag2: the offered QoS (transient local for latched topics)."""
    if topic.latched:  # keep-last 1, transient local
        return {_QOS_KEY: _QOS_TEMPLATE.format(history=1, depth=1, durability=1)}
    return {_QOS_KEY: _QOS_TEMPLATE.format(history=3, depth=0, durability=2)}  # as rosbag2 records: volatile
