"""A small URDF with a prismatic, a continuous and two revolute joints, for the scenario tests.

Its numbers (the limits the tests compare against) are the ones written in :data:`MINI_URDF`.
"""

from __future__ import annotations

from pathlib import Path

MINI_URDF = """<?xml version="1.0"?>
<robot name="mini">
  <link name="base"/>
  <link name="carriage"/>
  <link name="upper"/>
  <link name="fore"/>
  <link name="hand"/>
  <link name="tool"/>
  <joint name="slider" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.3" velocity="0.5" effort="10"/>
  </joint>
  <joint name="turn" type="continuous">
    <parent link="carriage"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit velocity="2.0" effort="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="2.0" effort="10"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="fore"/><child link="hand"/>
    <origin xyz="0.25 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="3.0" effort="10"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="hand"/><child link="tool"/>
    <origin xyz="0.1 0 0"/>
  </joint>
</robot>
"""
MINI_JOINTS = ("slider", "turn", "elbow", "wrist")
MINI_TYPES = ("prismatic", "continuous", "revolute", "revolute")
MINI_Q0 = [0.05, 0.3, 0.6, -0.8]  # [m, rad, rad, rad]: away from the stretched arm


def mini_urdf(folder: Path) -> Path:
    """Write :data:`MINI_URDF` into ``folder`` and return its path."""
    path = folder / "mini.urdf"
    path.write_text(MINI_URDF, encoding="utf-8")
    return path
