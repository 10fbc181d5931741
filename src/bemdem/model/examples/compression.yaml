# The paper's compression test (section 5): BEM upper half, DEM/FEM lower half, iterated
name: compression
description: >
  Malinowski et al., section 5. An a x 2a plate, a = 0.5 m, E = 100 GPa, nu = 0. The upper
  half is a finite BEM region (linear elements on the interface); the lower half bonded
  discs of radius 0.025 a on a square lattice (kn calibrated to the same modulus) with an
  FEM zone at its top that overlaps them. A uniform pressure of 0.05 GPa on top, the base
  fixed. The BEM is solved first with zero interface displacement; its interface forces are
  ramped into the DEM/FEM from zero to their value at 0.01 s and held to 0.02 s; the
  interface displacements go back to the BEM, accelerated by IQN-ILS, until eq. 24 holds
  with epsilon = 1e-4. Exact answer: u_y = -p y / E.
plane: strain
materials:
  rock: {E: 1.0e11, nu: 0.0, density: 2700.0}
subdomains:
  upper:
    type: bem
    region: finite
    material: rock
    boundary:
      - polygon: [[0.0, 0.5], [0.5, 0.5], [0.5, 1.0], [0.0, 1.0]]
        names: [interface, right, top, left]
        element: linear
        size: 0.025
    conditions:
      - {on: top, pressure: 5.0e7}
  lower:
    type: dem_fem
    material: rock
    fem:
      boundary:
        polygon: [[0.0, 0.4], [0.5, 0.4], [0.5, 0.5], [0.0, 0.5]]
        names: [fem_end, right, interface, left]
      element: quad4
      size: 0.025
    dem:
      region:
        polygon: [[0.0, 0.0], [0.5, 0.0], [0.5, 0.475], [0.0, 0.475]]
        names: [base, right, dem_end, left]
      packing: {kind: square, radius: 0.0125}
      bonds: {kn: auto, kt: auto, tensile_strength: null, shear_strength: null}
      damping: {kind: local, coefficient: 0.7}
    overlap: {weighting: linear, constraint: lagrange}
    quasi_static: {ramp: 0.01, total: 0.02}
    conditions:
      - {on: base, displacement: [0.0, 0.0]}
interfaces:
  - {between: [upper, lower], on: interface}
coupling:
  mode: iterative
  accelerator: {type: iqn-ils}
  tolerance: 1.0e-4
  max_iterations: 50
reference: {kind: uniaxial, base: 0.0, pressure: 5.0e7, material: rock}
output:
  probes:
    - name: axis
      points: [[0.25, 0.05], [0.25, 0.1], [0.25, 0.15], [0.25, 0.2], [0.25, 0.25],
               [0.25, 0.3], [0.25, 0.35], [0.25, 0.4], [0.25, 0.45], [0.25, 0.5],
               [0.25, 0.55], [0.25, 0.6], [0.25, 0.65], [0.25, 0.7], [0.25, 0.75],
               [0.25, 0.8], [0.25, 0.85], [0.25, 0.9], [0.25, 0.95], [0.25, 1.0]]
  vtk: true
  figures: true
  field: false
