# The paper's lower half-plate as bonded discs alone: a hexagonal block under pressure
name: dem_block
description: >
  The lower half of the paper's compression plate (a x a, a = 0.5 m) as bonded discs of
  radius 0.025 a on a hexagonal lattice, E = 100 GPa, nu = 0 (kn, kt calibrated: kn: auto),
  a uniform pressure of 0.05 GPa on top, ramped over 0.01 s and held to 0.02 s, the base
  fixed. The axial strain far from the ends is p / E' with E' the lattice's in-plane
  uniaxial modulus.
plane: strain
materials:
  rock: {E: 1.0e11, nu: 0.0, density: 2700.0}
subdomains:
  block:
    type: dem
    material: rock
    region:
      polygon: [[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]]
      names: [base, right, top, left]
    packing: {kind: hexagonal, radius: 0.0125}
    bonds: {kn: auto, kt: auto, tensile_strength: null, shear_strength: null, friction: 0.5}
    damping: {kind: local, coefficient: 0.7}
    quasi_static: {ramp: 0.01, total: 0.02}
    conditions:
      - {on: base, displacement: [0.0, 0.0]}
      - {on: top, pressure: 5.0e7}
output:
  probes:
    - name: axis
      points: [[0.25, 0.1], [0.25, 0.2], [0.25, 0.3], [0.25, 0.4]]
  vtk: true
  figures: true
