# Two KUKA LBR iiwa 14 arms holding a DLO by its ends above a table (dlo_drake; docs/method.md,
# Conventions and Arms). Load with Drake's model directives and a Parser whose package map has
# read models/package.xml (package://dlo_drake_models/...); see models/README.md.
#
# World frame: z up, the table top surface at z = 0. The DLO lies in the plane z = 0.05 m
# (the frame `dlo_plane`, the clamp height h): a planar gripper pose (x, y, phi) is the clamp
# frame pose X_WC = RigidTransform(RotationMatrix.MakeZRotation(phi), [x, y, h]).
#
# Layout. Both arms hang upside down from an overhead beam (gantry.sdf) 1.25 m above the table
# top: a base standing on the table or on a pedestal beside it cannot reach gripper 2's
# workspace in diagrams/mass_spring.yaml (x 0.27..0.78 m, y -0.38..0.61 m, a 1 m wide region:
# it needs the shoulder above the workspace; see models/README.md). iiwa_left (gripper 1, the
# colour-marked tool_left holding c_1) hangs behind gripper 1's side, at x = -0.40 m, base x
# axis along world +x; iiwa_right (gripper 2, tool_right holding c_N) hangs at x = 0.35 m, base
# x axis along world -x. `dlo-drake check-workspace` checks every tick of every scenario.
#
# The default joint positions put each clamp at the straight DLO's ends (scenario U1's start:
# (0, 0, phi = 0) and (0.7, 0, phi = pi)) with the tool vertical; they seed the workspace IK.

directives:
- add_model:
    name: table
    file: package://dlo_drake_models/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      translation: [0.35, 0.1, 0.0]

- add_model:
    name: gantry
    file: package://dlo_drake_models/gantry.sdf
- add_weld:
    parent: world
    child: gantry::frame

- add_frame:
    name: dlo_plane
    X_PF:
      base_frame: world
      translation: [0.0, 0.0, 0.05]

- add_model:
    name: iiwa_left
    file: package://dlo_drake_models/iiwa14/iiwa14.sdf
    default_joint_positions:
      iiwa_joint_1: [0.1152]
      iiwa_joint_2: [1.1687]
      iiwa_joint_3: [-0.0102]
      iiwa_joint_4: [1.1272]
      iiwa_joint_5: [0.2225]
      iiwa_joint_6: [-0.0425]
      iiwa_joint_7: [-0.3335]
- add_weld:
    parent: world
    child: iiwa_left::iiwa_link_0
    X_PC:
      translation: [-0.40, 0.05, 1.25]
      rotation: !Rpy { deg: [180.0, 0.0, 0.0] }
- add_model:
    name: tool_left
    file: package://dlo_drake_models/tools/dlo_tool_marked.sdf
- add_weld:
    parent: iiwa_left::iiwa_link_ee
    child: tool_left::tool_body

- add_model:
    name: iiwa_right
    file: package://dlo_drake_models/iiwa14/iiwa14.sdf
    default_joint_positions:
      iiwa_joint_1: [0.5621]
      iiwa_joint_2: [0.0504]
      iiwa_joint_3: [-0.39]
      iiwa_joint_4: [1.2477]
      iiwa_joint_5: [-0.0205]
      iiwa_joint_6: [1.2011]
      iiwa_joint_7: [-0.1651]
- add_weld:
    parent: world
    child: iiwa_right::iiwa_link_0
    X_PC:
      translation: [0.35, 0.05, 1.25]
      rotation: !Rpy { deg: [180.0, 0.0, 180.0] }
- add_model:
    name: tool_right
    file: package://dlo_drake_models/tools/dlo_tool.sdf
- add_weld:
    parent: iiwa_right::iiwa_link_ee
    child: tool_right::tool_body
