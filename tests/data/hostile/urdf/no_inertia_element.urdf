<?xml version="1.0"?>
<robot name="r">
  <link name="a"><inertial><mass value="1"/></inertial></link>
</robot>
