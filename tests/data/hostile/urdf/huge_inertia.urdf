<?xml version="1.0"?>
<robot name="r">
  <link name="a"><inertial><mass value="1"/><inertia ixx="1e300" iyy="1e300" izz="1e300" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
