# Mode flags of a DIABLO base, applied by DIABLO's controller when
# motion_msgs/MotionCtrl.mode_mark is true.
bool pitch_ctrl_mode
bool roll_ctrl_mode
bool height_ctrl_mode
bool stand_mode
bool jump_mode
bool split_mode
