<?xml version="1.0"?>
<!-- Registers this folder as the ROS-style package dlo_drake_models, so that a Drake
     PackageMap that has read this file (PackageMap.AddPackageXml("models/package.xml"))
     resolves package://dlo_drake_models/... to files under models/. -->
<package format="2">
  <name>dlo_drake_models</name>
  <version>0.1.0</version>
  <description>
    Robot, tool and scene models of dlo_drake (dual-arm shape control of a deformable linear
    object): a primitive-geometry KUKA LBR iiwa 14, the two DLO end tools, the table, the
    overhead frame and the two-arm model directives. No meshes and no outside packages.
  </description>
  <maintainer email="dlo-drake@example.com">dlo_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
