# Motion set-points of a DIABLO base, as DIABLO's controller reads them from
# motion_msgs/MotionCtrl.value (field list of DIABLO's diablo_interfaces, main branch).
# Written for topo-nav from that field list; keep names, types and order identical so
# the DDS type (and its RIHS01 hash) matches DIABLO's own build.
float64 forward
float64 left
float64 up
float64 roll
float64 pitch
float64 leg_split
