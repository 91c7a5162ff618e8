# FLORIS v4: wind from the north (0°), an inline turbine definition, two turbines 5 D apart
# north-south and one beside them to the east.
name: north_wind
floris_version: v4
farm:
  layout_x: [0.0, 0.0, 600.0]
  layout_y: [0.0, -630.0, 0.0]
  turbine_type:
    - turbine_type: demo_150m
      hub_height: 110.0
      rotor_diameter: 150.0
      TSR: 8.0
      power_thrust_table:
        rated_power: 6.0e6
        power: [0.0, 0.4, 0.4]
        thrust_coefficient: [0.0, 0.8, 0.8]
        wind_speed: [0.0, 10.0, 25.0]
flow_field:
  air_density: 1.2
  turbulence_intensities: [0.08]
  wind_directions: [0.0]
  wind_speeds: [10.0]
