# Circular tunnel in an infinite plane-strain rock mass under biaxial in-situ stress (Kirsch)
name: kirsch
description: >
  A circular excavation of radius 5 m in an infinite elastic rock mass, vertical in-situ
  stress 20 MPa and horizontal 10 MPa (K0 = 0.5), compression negative. Boundary
  elements on the wall only; compared with the Kirsch solution.
plane: strain
materials:
  rock: {E: 1.0e10, nu: 0.25, density: 2700.0}
insitu_stress: {sxx: -1.0e7, syy: -2.0e7, sxy: 0.0}
subdomains:
  rock:
    type: bem
    region: infinite
    material: rock
    boundary:
      - circle: {center: [0.0, 0.0], radius: 5.0}
        name: wall
        element: quadratic
        size: 0.5
    conditions: []          # the wall is traction-free: the in-situ traction is released
reference: {kind: kirsch, center: [0.0, 0.0], radius: 5.0}
output:
  probes:
    - name: springline      # radial line from the wall at theta = 0
      points: [[5.0, 0.0], [5.5, 0.0], [6.0, 0.0], [7.5, 0.0], [10.0, 0.0], [15.0, 0.0], [25.0, 0.0]]
    - name: crown           # radial line from the wall at theta = 90 deg
      points: [[0.0, 5.0], [0.0, 5.5], [0.0, 6.0], [0.0, 7.5], [0.0, 10.0], [0.0, 15.0], [0.0, 25.0]]
  vtk: true
  figures: true
