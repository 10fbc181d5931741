# The paper's lower half-plate as one DEM/FEM subdomain: discs below, an FEM zone on top
name: demfem_column
description: >
  The lower half of the paper's compression plate (a x a, a = 0.5 m): bonded discs of
  radius 0.025 a on a square lattice (E = 100 GPa, nu = 0, kn calibrated), an FEM zone of
  quad4 elements over the top 0.15 m that overlaps the discs by 0.1 m, tied by Lagrange
  multipliers with linear bridging weights. A uniform pressure of 0.05 GPa on the top of
  the FEM zone, ramped over 0.01 s and held to 0.02 s; the base fixed. Exact answer:
  u_y = -p y / E.
plane: strain
materials:
  rock: {E: 1.0e11, nu: 0.0, density: 2700.0}
subdomains:
  lower:
    type: dem_fem
    material: rock
    fem:
      boundary:
        polygon: [[0.0, 0.35], [0.5, 0.35], [0.5, 0.5], [0.0, 0.5]]
        names: [fem_end, right, top, left]
      element: quad4
      size: 0.025
    dem:
      region:
        polygon: [[0.0, 0.0], [0.5, 0.0], [0.5, 0.45], [0.0, 0.45]]
        names: [base, right, dem_end, left]
      packing: {kind: square, radius: 0.0125}
      bonds: {kn: auto, kt: auto, tensile_strength: null, shear_strength: null, friction: 0.5}
      damping: {kind: local, coefficient: 0.7}
    overlap: {weighting: linear, constraint: lagrange}
    quasi_static: {ramp: 0.01, total: 0.02}
    conditions:
      - {on: base, displacement: [0.0, 0.0]}
      - {on: top, pressure: 5.0e7}
output:
  probes:
    - name: axis
      points: [[0.25, 0.1], [0.25, 0.2], [0.25, 0.3], [0.25, 0.4], [0.25, 0.5]]
  vtk: true
  figures: true
