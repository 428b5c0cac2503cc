#!/usr/bin/env python3
"""Writes a straight drive of LENGTH metres at 10 m/s behind a car, past parked cars every
12.5 m (alternating sides) between two house fronts: the scenario of the README's memory
measurement of a grid that follows the vehicle.

    python3 scripts/straight_drive.py 1000 > drive_1000m.ron
    dsgrid run drive_1000m.ron --config FOLLOW.ron --tracker configs/traffic.ron --out out
"""
import sys


def scenario(length: int) -> str:
    cars = []
    k = 0
    while 10 + 12.5 * k < length:
        y = "-5.5" if k % 2 == 0 else "7.0"
        cars.append(
            f'            (name: "parked_{k}", shape: Box(center: ({int(10 + 12.5 * k)}, {y}, 0.75), '
            "half_extents: (2.25, 0.9, 0.75), yaw: 0), reflectivity: 0.3),"
        )
        k += 1
    half = length / 2
    houses = [
        f'            (name: "houses_{side}", shape: Box(center: ({half:.1f}, {y}, 3), '
        f"half_extents: ({half + 10:.1f}, 0.3, 3), yaw: 0), reflectivity: 0.35),"
        for side, y in (("south", "-12"), ("north", "13.5"))
    ]
    return "\n".join(
        [
            "Scenario(",
            f'    name: "drive_{length}m",',
            f'    description: "A {length} m straight drive at 10 m/s past parked cars behind a car",',
            f"    duration: {length / 10 - 0.5},",
            "    seed: 3,",
            "    world: (",
            "        ground: (relief: (rms: 0.01, wavelength: 3.0)),",
            "        objects: [",
            *cars,
            *houses,
            "        ],",
            "    ),",
            "    movers: [",
            "        (",
            '            name: "car_ahead",',
            "            shape: Box(center: (0, 0, 0.75), half_extents: (2.25, 0.9, 0.75)),",
            "            trajectory: Velocity(start: (x: 20, y: 0), vx: Constant(10.0), vy: Constant(0.0)),",
            "        ),",
            "    ],",
            f"    ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: {length + 30}, y: 0)], speed: 10.0)),",
            "    sensors: [",
            "        (name: \"front_left\", position: (1.2, 0.7, 1.9), pitch: 4.0, yaw: 20.0),",
            "        (name: \"front_right\", position: (1.2, -0.7, 1.9), pitch: 4.0, yaw: -20.0),",
            "    ],",
            ")",
            "",
        ]
    )


if __name__ == "__main__":
    if len(sys.argv) != 2 or not sys.argv[1].isdigit() or int(sys.argv[1]) < 20:
        sys.exit("usage: straight_drive.py LENGTH_M (a whole number of metres, at least 20)")
    sys.stdout.write(scenario(int(sys.argv[1])))
