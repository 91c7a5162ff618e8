name: demo 130 m turbine
hub_height: 110.0
rotor_diameter: 130.0
