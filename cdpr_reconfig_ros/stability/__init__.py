"""Whether a cable configuration holds the platform at a pose (paper Eqs. 10, 13-17): the
solvability of the wrench (:mod:`.solvability`), the force distribution (:mod:`.forces`), the
stiffness (:mod:`.stiffness`), the batched criterion and its compiled kernel (:mod:`.criterion`,
:mod:`.kernel`), forward kinematics (:mod:`.forward_kinematics`), minimal-stable workspaces
(:mod:`.workspace`) and their hull check (:mod:`.hull_check`)."""
