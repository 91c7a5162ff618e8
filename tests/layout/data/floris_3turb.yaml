# A FLORIS v4 input file (written from the FLORIS v4 input documentation): three NREL 5MW
# turbines in a row along the wind from the west.
name: three_in_a_row
description: Three turbines, 5 D apart, wind from the west
floris_version: v4
logging:
  console: {enable: true, level: WARNING}
  file: {enable: false, level: WARNING}
solver:
  type: turbine_grid
  turbine_grid_points: 3
farm:
  layout_x: [0.0, 630.0, 1260.0]
  layout_y: [0.0, 0.0, 0.0]
  turbine_type: [nrel_5MW]
flow_field:
  air_density: 1.225
  reference_wind_height: -1
  turbulence_intensities: [0.06]
  wind_directions: [270.0]
  wind_shear: 0.12
  wind_speeds: [8.0]
  wind_veer: 0.0
wake:
  model_strings:
    combination_model: sosfs
    deflection_model: gauss
    turbulence_model: crespo_hernandez
    velocity_model: gauss
