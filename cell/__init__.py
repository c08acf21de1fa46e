"""The cell model shared by every process: scenario schema, layout, robot specs, geometry.

The simulator (``world_sim``), the onboard computer (``robot_agent``) and the workcell computer
(``workcell_server``) stand side by side on this package and on ``protocol``; none of them
imports another. Nothing here opens a session or steps a world.

    from cell.scenario import load_scenario
    from cell.geometry import arc_pose, wrap_angle
"""
