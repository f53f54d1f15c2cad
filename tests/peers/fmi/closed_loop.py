"""FMPy as the master of a closed loop of two FMUs: qfi's exported controller and a plant.

    closed_loop.py loop PLANT.fmu CONTROLLER.fmu DURATION TS DT OUT.csv
        Gauss-Seidel at every sample t_k = k*TS: the plant's theta to the controller as
        e = 0 - theta, the controller's step, its u to the plant, then the plant's steps of DT
        to t_k+1 (both by FMPy's FMU2Slave). Writes t, theta, dtheta, z, dz, u per sample.
    closed_loop.py forces PLANT.fmu RECORD.csv TS OUT.csv
        FMPy runs the plant alone (Co-Simulation) under the forces of qfi's record, each held
        over its sample; writes t, theta, dtheta, z, dz.
"""
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def slave(path, name):
    md = read_model_description(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def loop(plant_path, controller_path, duration, ts, dt, out):
    plant, pv = slave(plant_path, "plant")
    ctl, cv = slave(controller_path, "controller")
    states = [pv[n] for n in ("theta", "dtheta", "z", "dz")]
    samples, substeps = round(duration / ts), round(ts / dt)
    rows = []
    for k in range(samples):
        t = k * ts
        x = plant.getReal(states)
        ctl.setReal([cv["e"]], [0.0 - x[0]])
        ctl.doStep(currentCommunicationPoint=t, communicationStepSize=ts)
        (u,) = ctl.getReal([cv["u"]])
        rows.append([t, *x, u])
        plant.setReal([pv["u"]], [u])
        for j in range(substeps):
            plant.doStep(currentCommunicationPoint=t + j * dt, communicationStepSize=dt)
    for s in (plant, ctl):
        s.terminate()
        s.freeInstance()
    np.savetxt(out, np.array(rows), delimiter=",", header="t,theta,dtheta,z,dz,u", comments="", fmt="%.17g")


def forces(plant_path, record, ts, out):
    data = np.genfromtxt(record, delimiter=",", names=True)
    u = data["u"][:-1]
    plant, pv = slave(plant_path, "plant")
    states = [pv[n] for n in ("theta", "dtheta", "z", "dz")]
    # Steps of exactly TS from k * TS, the force of sample k held over each. (simulate_fmu's
    # steps are differences of its communication points, off TS by an ulp at times: the
    # inverted pole, unstable without its controller, amplifies that.)
    rows = [[0.0, *plant.getReal(states)]]
    for k, force in enumerate(u):
        plant.setReal([pv["u"]], [float(force)])
        plant.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
        rows.append([(k + 1) * ts, *plant.getReal(states)])
    plant.terminate()
    plant.freeInstance()
    np.savetxt(out, np.array(rows), delimiter=",", header="t,theta,dtheta,z,dz", comments="", fmt="%.17g")


if __name__ == "__main__":
    if sys.argv[1] == "loop":
        loop(sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6]), sys.argv[7])
    else:
        forces(sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5])
