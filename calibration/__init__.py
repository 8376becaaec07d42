"""Eye-in-hand calibration of the wrist camera: a ChArUco target seen from several arm
poses (:mod:`calibration.charuco`) and the hand-eye solve ``A X = X B``
(:mod:`calibration.hand_eye`)."""
