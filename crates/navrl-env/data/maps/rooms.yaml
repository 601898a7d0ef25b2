# Test map 4 as a ROS map_server map (made from rooms.src.toml by the diffdrive_maps example).
image: rooms.png
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
