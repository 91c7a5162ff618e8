name: IEA Wind Task 37 Case study 1+2, 16WT Wind Farm
layouts: 
    initial_layout: 
        coordinates:
            x: [
                0., 650., 200.861, -525.861, -525.861, 200.861, 1300., 1051.7221,
                401.7221, -401.7221, -1051.7221, -1300., -1051.7221, -401.7221,
                401.7221, 1051.7221
            ]
            y: [
                0., 0., 618.1867, 382.0604, -382.0604, -618.1867, 0., 764.1208,
                1236.3735, 1236.3735, 764.1208, 0., -764.1208, -1236.3735, -1236.3735,
                -764.1208
            ]
turbines:
    name: IEA Wind Task 37 case study 3.35MW Onshore Reference Turbine
    performance:
        rated_power: 3350000
        rated_wind_speed: 9.8
        cutin_wind_speed: 4.0
        cutout_wind_speed: 25.0
        Ct_curve:
            Ct_values: [0, 0, 0.888888889, 0.888888889, 0, 0]
            Ct_wind_speeds: [0, 3.99, 4, 25, 25.01, 100.0]
    hub_height: 110.0
    rotor_diameter: 130.0
