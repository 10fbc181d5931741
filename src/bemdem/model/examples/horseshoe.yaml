# A horseshoe tunnel in an infinite rock mass under anisotropic in-situ stress
name: horseshoe
description: >
  A 10 m wide horseshoe excavation (semicircular crown on straight walls, flat invert) in
  an infinite plane-strain rock mass, horizontal in-situ stress 1.5 times the vertical.
  The corners of the invert concentrate stress; no closed-form solution exists.
plane: strain
materials:
  rock: {E: 2.0e10, nu: 0.2, density: 2600.0}
insitu_stress: {sxx: -1.5e7, syy: -1.0e7, sxy: 0.0}
subdomains:
  rock:
    type: bem
    region: infinite
    material: rock
    boundary:
      - polygon: [[-5.0, -4.0], [5.0, -4.0], [5.0, 0.0], [4.83, 1.294], [4.33, 2.5],
                  [3.536, 3.536], [2.5, 4.33], [1.294, 4.83], [0.0, 5.0], [-1.294, 4.83],
                  [-2.5, 4.33], [-3.536, 3.536], [-4.33, 2.5], [-4.83, 1.294], [-5.0, 0.0]]
        names: [invert, wall, crown, crown, crown, crown, crown, crown, crown, crown, crown,
                crown, crown, crown, wall]
        element: quadratic
        size: 0.4
    conditions: []
output:
  probes:
    - name: sidewall
      points: [[5.0, -2.0], [6.0, -2.0], [8.0, -2.0], [12.0, -2.0], [20.0, -2.0]]
    - name: above_crown
      points: [[0.0, 5.0], [0.0, 6.0], [0.0, 8.0], [0.0, 12.0], [0.0, 20.0]]
