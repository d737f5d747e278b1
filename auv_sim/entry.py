"""Console entry points of the lab's node executables (`auv_control.runtime.entry` has the
vehicle's): quiet SIGINT/SIGTERM from the first instruction, then the node module's main.

    python -m auv_sim.entry simulator --ros-args -p scenario:=pushes

``python -m auv_sim.entry`` also runs the vehicle's executables, so that one command line
starts any node of the suite.
"""
from __future__ import annotations

import sys

from auv_control.runtime.entry import EXECUTABLES as VEHICLE_EXECUTABLES
from auv_control.runtime.entry import command_line, make_entry

#: the lab's executable -> module whose ``main(args)`` runs it
EXECUTABLES = {
    'simulator': 'auv_sim.nodes.simulator',
    'disturbance': 'auv_sim.nodes.disturbance',
}

simulator = make_entry('simulator', EXECUTABLES['simulator'])
disturbance = make_entry('disturbance', EXECUTABLES['disturbance'])


if __name__ == '__main__':
    sys.exit(command_line({**VEHICLE_EXECUTABLES, **EXECUTABLES}, 'auv_sim.entry'))
