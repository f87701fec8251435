"""One structure description (issue 21), first building block: beam members and their modes.

* :mod:`flexbeam.structure.member`: :class:`Member` (sections, lumped bodies, damping, attachment);
* :mod:`flexbeam.structure.fe`: Hermite / quadratic finite elements of a member;
* :mod:`flexbeam.structure.integrals`: :func:`member_modes` -> :class:`MemberModes` (the
  flexbeam.structure.modes.ModalIntegrals of the member, modal damping, frequencies, point_eval).

Not wired into the runtime or the scene files yet (docs/structure.md).
"""

from flexbeam.structure.integrals import MemberModes, ModalDamping, member_modes
from flexbeam.structure.member import Damping, LumpedBody, Member, Section

__all__ = ["Member", "Section", "LumpedBody", "Damping", "member_modes", "MemberModes",
           "ModalDamping"]
