# The thesis's payload (Ch. 4.3.3, SPEC section 8): about half the arm's rated payload.
name: steel_beam_1200mm
mass_kg: 12.2                       # thesis: hollow steel beam 1.2 m, 51 x 76 mm, wall 6.5 mm
# CM in tool0: the beam is clamped at mid-length with its 76 mm side normal to the tool plate,
# so its centroid sits half the section depth (38 mm) beyond tool0 (our estimate; not stated).
com_m: [0.0, 0.0, 0.038]
inertia_diag_kg_m2: [1.5, 0.12, 1.5]  # thesis, about the CM in the end-effector frame (long axis y)
