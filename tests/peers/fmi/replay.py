"""FMPy runs an FMU qfi exported on a record qfi wrote, as an FMI user would.

    replay.py controller FMU RECORD.csv TS VAR=COLUMN...
        FMPy's simulate_fmu drives the sampled controller FMU with e = 0 - theta of each row of
        `qfi simulate`'s record and records the outputs; prints, per VAR, the largest
        difference from the record's COLUMN. It then checks the FMU state: saved mid-run,
        serialized and restored, the same steps give the same outputs.
    replay.py fc FMU ROWS.fld
        FMPy drives the FC FMU with each row's inputs of a `qfi kb eval` table; prints the
        largest relative difference of the outputs.
"""
import json
import sys

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave


def controller(fmu, record, ts, pairs):
    data = np.genfromtxt(record, delimiter=",", names=True)
    t = data["t"][:-1]  # the last row is the run's end, where no sample is taken
    e = 0.0 - data["theta"][:-1]
    signals = np.array(list(zip(t, e)), dtype=[("time", np.float64), ("e", np.float64)])
    names = [p.split("=")[0] for p in pairs]
    result = simulate_fmu(fmu, start_time=0.0, stop_time=float(t[-1]) + ts, step_size=ts,
                          output_interval=ts, input=signals, output=names, validate=True)
    # Sample k, taken at t_k from the input set there, is the output after the step to t_k+1.
    worst = {}
    for p in pairs:
        var, col = p.split("=")
        worst[var] = float(np.max(np.abs(result[var][1:len(t) + 1] - data[col][:-1])))
    worst["rows"] = int(len(t))
    worst["state_roundtrip"] = state_roundtrip(fmu, e, ts, names)
    return worst


def state_roundtrip(path, e, ts, names):
    """Steps 200 samples, saves the state (and serializes it), steps 100 more; restores the
    state both ways and steps the same 100 again: the largest difference of the outputs."""
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="state")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    outs = [vr[n] for n in names]

    def run(k0, k1):
        got = []
        for k in range(k0, k1):
            fmu.setReal([vr["e"]], [float(e[k])])
            fmu.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
            got.append(fmu.getReal(outs))
        return np.array(got)

    run(0, 200)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    first = run(200, 300)
    fmu.setFMUstate(state)
    again = run(200, 300)
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    third = run(200, 300)
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    fmu.terminate()
    fmu.freeInstance()
    return float(max(np.max(np.abs(first - again)), np.max(np.abs(first - third))))


def fc(fmu, fld):
    with open(fld) as f:
        header = f.readline().split()
        rows = np.array([[float(x) for x in line.split()] for line in f if line.strip()])
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fc")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    worst = 0.0
    for k, row in enumerate(rows):
        slave.setReal([vr[n] for n in ins], [float(row[header.index(n)]) for n in ins])
        slave.doStep(currentCommunicationPoint=float(k), communicationStepSize=1.0)
        got = slave.getReal([vr[n] for n in outs])
        for n, g in zip(outs, got):
            want = row[header.index(n)]
            worst = max(worst, abs(g - want) / max(abs(want), 1.0))
    slave.terminate()
    slave.freeInstance()
    return {"rows": int(len(rows)), "relative": worst}


if __name__ == "__main__":
    if sys.argv[1] == "controller":
        print(json.dumps(controller(sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5:])))
    else:
        print(json.dumps(fc(sys.argv[2], sys.argv[3])))
