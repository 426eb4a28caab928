"""q_ref (Sect. 4.4): the reference P1 tracks in place of q0, on the footholds.

One concern a file: :mod:`.footholds` (the q_ref, :class:`FootholdQRef`: what each part is
for, P2 and P3 through it, the inputs a residual would offset), :mod:`.contacts` (contact
latching and debounce), :mod:`.targets` (held and swing foot targets, the leg IK), :mod:`.cop`
(the ankle CoP/DCM loop), :mod:`.reach` (the pelvis height for the ground the feet measure),
:mod:`.compliance` (each leg's yield to the force beyond the plan's share),
:mod:`.kernel` (the compiled step and its records: the desired ZMP
p_d is written there), :mod:`.settings` (:class:`QRefConfig` and the settings record)."""

from bipedrl.control.qref.footholds import FootholdQRef
from bipedrl.control.qref.settings import QRefConfig

__all__ = ["FootholdQRef", "QRefConfig"]
