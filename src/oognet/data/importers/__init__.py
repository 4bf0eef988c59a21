"""Converters of public grasp datasets into this package's format (:mod:`oognet.data.format`).

Angle conventions (ours: θ from image +x towards +y, y down, i.e. clockwise on screen; the
opening ``w`` lies along θ):

* Cornell, OCID_grasp, VMRD list four corners per rectangle; edge 0→1 is the gripper opening
  (the convention of the widely used GG-CNN loaders), so ``θ = atan2(y1 − y0, x1 − x0)`` in
  pixel coordinates, ``w = |p1 − p0|``, ``h = |p2 − p1|``.
* Jacquard's ``x;y;θ;w;h`` has θ in degrees in the same sense as ours (GG-CNN builds the
  opening direction ``(cos θ, sin θ)`` in x-right/y-down pixels from it), so ``θ_ours =
  radians(θ)``; ``w`` is the opening, ``h`` the jaw size.

Entries that cannot be converted raise :class:`~oognet.data.format.GraspDatasetError` naming
the file and entry; with ``skip_invalid=True`` they are skipped and listed, with the reason, in
the dataset's ``info["skipped"]`` and the returned list, never dropped silently.
"""
