"""The fo_quad graph on one scenario: plant, reference, both loops and the recorder.

    ros2 launch fo_quad sim.launch.py
    ros2 launch fo_quad sim.launch.py controller:=lqr payload:=4 tau:=0.1 bag:=bags/lqr_4_01
    ros2 launch fo_quad sim.launch.py attitude_controller:=none    # your own attitude node holds that loop

Each argument is the node parameter of the same name (``ros2 launch fo_quad sim.launch.py
--show-args`` lists them); a bad value is refused by the node that takes it, which exits 2
naming it.  ``position_controller`` and ``attitude_controller`` are each loop's law (default:
``controller``), or ``none`` to leave that loop to a node of your own (docs/contract.md).
``params_file`` is a ROS parameter file given to every node after the arguments, so what it
names wins.  The nodes exit when the run is over; the bag is then analysed with
``fo-quad analyze BAG``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler, Shutdown
from launch.conditions import UnlessCondition
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

#: The exit code of a node that refused its parameters (the run never started).
BAD_PARAMETERS = 2

#: (name, default, description) of every argument.
ARGUMENTS = (
    ("controller", "rbf_adfobc", "law of both loops: rbf_adfobc | fopid | lqr (or an installed law)"),
    ("position_controller", LaunchConfiguration("controller"),
     "law of the position loop, or none to leave the loop to your own node (default: controller)"),
    ("attitude_controller", LaunchConfiguration("controller"),
     "law of the attitude loop, or none to leave the loop to your own node (default: controller)"),
    ("payload", "2.0", "payload disturbance d3 [m/s^2] (the paper's 0, 2, 4, 6)"),
    ("tau", "0.05", "input transport delay [s]"),
    ("beta", "0.5", "fractional order of RBF-ADFOBC, in (-1, 1)"),
    ("duration", "30.0", "simulated seconds"),
    ("mode", "lockstep", "lockstep | realtime"),
    ("bag", "", "rosbag2 directory the recorder writes (default bags/run-<date>-<time>)"),
    ("namespace", "", "namespace of every node (a second vehicle: /uav2)"),
    ("use_sim_time", "false", "the nodes' ROS time from /clock"),
    ("params_file", PathJoinSubstitution([FindPackageShare("fo_quad"), "config", "launch_params.yaml"]),
     "a ROS parameter file for every node (default: one that sets nothing)"),
)

GRAPH = ["plant", "reference", "position_controller", "attitude_controller", "recorder"]


def _is_none(name):
    return PythonExpression(["'", LaunchConfiguration(name), "' == 'none'"])


def generate_launch_description():
    """The graph's five nodes with the arguments above (what ``ros2 launch`` calls)."""
    arg = LaunchConfiguration

    def number(name):
        return ParameterValue(arg(name), value_type=float)

    def node(executable, parameters, **kwargs):
        common = {"graph_nodes": GRAPH, "use_sim_time": ParameterValue(arg("use_sim_time"), value_type=bool)}
        return Node(package="fo_quad", executable=executable, namespace=arg("namespace"), output="screen",
                    parameters=[{**common, **parameters}, arg("params_file")], **kwargs)

    def refused(event, _context):
        # A node that refused its parameters leaves the others waiting for it: end the launch,
        # naming it (any other exit is the run's own end, and every node leaves by itself).
        if event.returncode == BAD_PARAMETERS:
            return [Shutdown(reason=f"{event.action.name} refused its parameters (exit 2): see its log above")]
        return None

    duration = number("duration")
    bag = PythonExpression(["'", arg("bag"), "' or time.strftime('bags/run-%Y%m%d-%H%M%S')"],
                           python_modules=["time"])
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in ARGUMENTS]
        + [
            node("recorder", {"bag": ParameterValue(bag, value_type=str)}),
            node("reference", {"duration": duration}),
            node("position_controller", {"controller": ParameterValue(arg("position_controller"), value_type=str),
                                         "beta": number("beta")},
                 condition=UnlessCondition(_is_none("position_controller"))),
            node("attitude_controller", {"controller": ParameterValue(arg("attitude_controller"), value_type=str),
                                         "beta": number("beta")},
                 condition=UnlessCondition(_is_none("attitude_controller"))),
            node("plant", {"payload": number("payload"), "tau": number("tau"), "duration": duration,
                           "mode": ParameterValue(arg("mode"), value_type=str)}),
        ]
        + [RegisterEventHandler(OnProcessExit(on_exit=refused))])
