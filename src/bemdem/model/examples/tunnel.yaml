# A circular tunnel in an infinite elastic rock mass under in-situ stress, excavated in stages
name: tunnel
description: >
  A tunnel of radius a = 2 m in plane strain, E = 10 GPa, nu = 0.2, under a vertical in-situ
  stress of 10 MPa and a horizontal one of 5 MPa (K0 = 0.5; compression negative). An infinite
  BEM region lies outside the interface circle r = 3a; inside it a DEM/FEM annulus: bonded
  discs (hexagonal lattice, radius a/40) out to 2.2a, an FEM ring from 2a to 3a overlapping
  them by four disc diameters. The in-situ stress is installed in both (initial stresses, bond pre-strains), the discs
  inside the opening are replaced by their action on the wall, which is released in stages
  from 100% to 0% support; at each stage the DEM/FEM is relaxed and iterated with the BEM
  until eq. 24 holds. Bonds unbreakable: the answer is Kirsch's. Set
  subdomains.near.dem.bonds.tensile_strength and shear_strength (Pa) to let them crack.
plane: strain
materials:
  rock: {E: 1.0e10, nu: 0.2, density: 2600.0}
insitu_stress: {sxx: -5.0e6, syy: -1.0e7, sxy: 0.0}
subdomains:
  far:
    type: bem
    region: infinite
    material: rock
    boundary:
      - circle: {center: [0.0, 0.0], radius: 6.0}
        name: interface
        element: linear
        size: 0.4
  near:
    type: dem_fem
    material: rock
    fem:
      boundary: {annulus: {center: [0.0, 0.0], inner: 4.0, outer: 6.0}, names: [fem_end, interface]}
      element: quad4
      size: 0.4
    dem:
      region: {annulus: {center: [0.0, 0.0], inner: 0.0, outer: 4.4}, names: [centre, dem_end]}
      packing: {kind: hexagonal, radius: 0.05}
      bonds: {kn: auto, kt: auto, tensile_strength: null, shear_strength: null, friction: 0.5}
      damping: {kind: local, coefficient: 0.7}
    overlap: {weighting: linear, constraint: lagrange}
    quasi_static: {tolerance: 1.0e-5}
    excavation:
      circle: {center: [0.0, 0.0], radius: 2.0}
      name: wall
      stages: [1.0, 0.7, 0.4, 0.1, 0.0]
interfaces:
  - {between: [far, near], on: interface}
coupling:
  mode: iterative
  accelerator: {type: iqn-ils}
  tolerance: 1.0e-4
  max_iterations: 50
output:
  probes:
    - name: crown_line
      points: [[0.0, 2.3], [0.0, 2.6], [0.0, 3.0], [0.0, 4.0], [0.0, 5.0], [0.0, 7.0], [0.0, 10.0]]
    - name: springline
      points: [[2.3, 0.0], [2.6, 0.0], [3.0, 0.0], [4.0, 0.0], [5.0, 0.0], [7.0, 0.0], [10.0, 0.0]]
  vtk: true
  figures: true
  field: false
