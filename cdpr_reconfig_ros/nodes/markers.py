"""``/cdpr/markers``: the simulated cell as a visualization_msgs/MarkerArray for RViz and Foxglove
(frame box, frame and platform anchors, platform, cables coloured by tension, the current step)."""

from __future__ import annotations

from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .. import scene
from . import conversions as conv

FRAME_COLOUR = ColorRGBA(r=0.8, g=0.8, b=0.85, a=1.0)
ANCHOR_COLOUR = ColorRGBA(r=0.2, g=0.2, b=0.2, a=1.0)
PLATFORM_COLOUR = ColorRGBA(r=0.95, g=0.65, b=0.1, a=0.8)


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _marker(ns: str, kind: int, header, scale: float, colour: ColorRGBA) -> Marker:
    m = Marker(header=header, ns=ns, id=0, type=kind, action=Marker.ADD, color=colour)
    m.pose.orientation.w = 1.0
    m.scale = Vector3(x=float(scale), y=float(scale), z=float(scale))
    return m


def cell_markers(robot, sim, status, header) -> MarkerArray:
    """The markers of the simulated state ``sim`` (WinchSimulation) and the execution ``status``."""
    eq = sim.equilibrium
    frame = _marker("frame", Marker.LINE_LIST, header, 0.02, FRAME_COLOUR)
    frame.points = [_point(p) for edge in scene.box_edges(robot.bounds_min, robot.bounds_max) for p in edge]
    anchors = _marker("frame_anchors", Marker.SPHERE_LIST, header, 0.08, ANCHOR_COLOUR)
    anchors.points = [_point(p) for p in robot.frame_anchors]
    platform = _marker("platform", Marker.CUBE, header, 1.0, PLATFORM_COLOUR)
    centre, size = scene.platform_extent(robot)
    platform.pose = conv.pose_msg(sim.pose)
    platform.pose.position = _point(eq.position + eq.rotation @ centre)
    platform.scale = Vector3(x=float(size[0]), y=float(size[1]), z=float(size[2]))
    cables = _marker("cables", Marker.LINE_LIST, header, 0.015, ANCHOR_COLOUR)
    configuration = [w.connection for w in sim.attached()]
    for segment, tension in zip(
        scene.cable_segments(robot, configuration, eq.position, eq.rotation), eq.tensions, strict=False
    ):
        r, g, b, a = scene.tension_colour(float(tension), robot.force_min, robot.force_max)
        cables.points += [_point(segment[0]), _point(segment[1])]
        cables.colors += [ColorRGBA(r=r, g=g, b=b, a=a)] * 2
    text = _marker("step", Marker.TEXT_VIEW_FACING, header, 0.15, ANCHOR_COLOUR)
    text.pose.position = _point(eq.position + [0.0, 0.0, 0.6])
    text.text = (
        f"{status.state}: step {max(status.step_index, 0)}/{max(status.step_count - 1, 0)} "
        f"{status.action}, {len(configuration)} cables"
    )
    return MarkerArray(markers=[frame, anchors, platform, cables, text])
