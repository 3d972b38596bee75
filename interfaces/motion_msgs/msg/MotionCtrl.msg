# DIABLO motion command, published on diablo/MotionCmd.
# mode_mark false: the controller applies `value` as motion set-points;
# mode_mark true: it applies the `mode` flags.
bool mode_mark
MovementCtrlData value
MovementCtrlMode mode
