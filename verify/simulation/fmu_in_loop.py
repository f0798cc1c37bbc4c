"""The exported FMUs in the loop: fmpy, the FMI library a user's tools would use, runs them.

:class:`FmuStepComputer` instantiates an export's NAME.fmu
(``aff.design.export.fmu``) with fmpy's ``FMU2Slave`` and steps it once per
sample, with the interface of ``aff.design.dp.computer.DpComputer``, so
``aff.verify.simulation.vessel`` closes the loop through the FMI calls a
co-simulation master makes: set the inputs, ``fmi2DoStep``, get the outputs.
:class:`FmuPlant` does the same for the plant FMU of ``aff export-plant``
(``aff.design.export.plant``), as the simulation's plant and thrusters.
"""

import shutil

import numpy as np

from aff.design.dp.computer import ThrusterCommand


class FmuStepComputer:
    """A DP computer backed by an FMU of the exported step, run by fmpy.

    The FMU is extracted and instantiated at the first sample, when the
    numbers of position references, compasses and gyros (its fixed
    parameters) are known from the measurement.

    Parameters
    ----------
    fmu : path-like
        NAME.fmu of ``aff export --fmu``.
    instance_name : str
        The instance's name in fmpy's log.
    unzipped : path-like, optional
        A folder the FMU is extracted in already, to share one loaded binary
        between instances (default: a folder of its own, removed by ``close``).

    Notes
    -----
    The outputs of ``fmi2DoStep(t, h)`` are applied at t, as the C step in
    the loop applies its command (``aff.design.export.fmu``, Timing).
    """

    def __init__(self, fmu, instance_name="aff", unzipped=None):
        from fmpy import extract, read_model_description  # a test and FMU dependency

        self.description = read_model_description(str(fmu))
        self._owned = unzipped is None
        self._directory = extract(str(fmu)) if unzipped is None else str(unzipped)
        self.instance_name = instance_name
        variables = self.description.modelVariables
        self.references = {v.name: v.valueReference for v in variables}
        self._inputs = [v.valueReference for v in variables
                        if v.type == "Real" and v.causality == "input"]
        outputs = [v for v in variables if v.type == "Real" and v.causality == "output"]
        self._outputs = [v.valueReference for v in outputs]
        names = [v.name for v in outputs]
        self._tau = [names.index(f"tau.{axis}") for axis in "XYN"]
        self._delta = [names.index(f"delta_hat.{axis}") for axis in "XYN"]
        self._thrust = [i for i, name in enumerate(names) if name.endswith("].thrust")]
        self._angle = [i for i, name in enumerate(names) if name.endswith("].angle")]
        sizes = {}
        for v in variables:
            if v.type == "Real" and v.causality == "input":
                group = v.name.split("[")[0].split(".")[0]
                sizes[group] = sizes.get(group, 0) + 1
        self._sizes = sizes
        self.step_size = float(self.description.defaultExperiment.stepSize)
        self.slave, self.steps, self._last = None, 0, np.zeros(len(self._outputs))

    def _start(self, references, compasses, gyros):
        from fmpy.fmi2 import FMU2Slave

        slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self._directory,
                          modelIdentifier=self.description.coSimulation.modelIdentifier,
                          instanceName=self.instance_name)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setInteger([self.references[name] for name in ("references", "compasses", "gyros")],
                         [references, compasses, gyros])
        slave.exitInitializationMode()
        self.slave = slave

    def _input_vector(self, measurement, reference, thrust_feedback):
        """The Real inputs in value-reference order; slots past the counts are zero."""
        sizes = self._sizes
        blocks = []
        if "accelerometer" in sizes:
            blocks.append(np.asarray(measurement.accelerations, dtype=float))
        for group, values in (("position_reference", measurement.position),
                              ("compass", measurement.heading), ("gyro", measurement.gyro)):
            values = np.atleast_1d(np.asarray(values, dtype=float))
            blocks.append(np.concatenate([values, np.zeros(sizes[group] - values.size)]))
        blocks += [np.asarray(reference, dtype=float).ravel(),
                   np.asarray(thrust_feedback, dtype=float)]
        vector = np.concatenate(blocks)
        if vector.size != len(self._inputs):           # fmpy would pad a short list with zeros
            raise ValueError(f"{vector.size} input values for the FMU's {len(self._inputs)}")
        return vector

    @property
    def delta(self):
        """The controller's disturbance estimate [N, N, N m] after the last step."""
        return self._last[self._delta].copy()

    def step(self, measurement, reference, thrust_feedback, engaged=True):
        """One sample through the FMU; the interface of ``DpComputer.step``."""
        if self.slave is None:
            self._start(np.size(measurement.position) // 2, np.size(measurement.heading),
                        np.size(measurement.gyro) // 3)
        self.slave.setReal(self._inputs,
                           self._input_vector(measurement, reference, thrust_feedback).tolist())
        self.slave.setBoolean([self.references["engaged"]], [bool(engaged)])
        self.slave.doStep(currentCommunicationPoint=self.steps * self.step_size,
                          communicationStepSize=self.step_size)
        self.steps += 1
        self._last = np.array(self.slave.getReal(self._outputs))
        status = self.slave.getInteger([self.references["status"]])[0]
        return ThrusterCommand(self._last[self._tau], self._last[self._thrust],
                               self._last[self._angle], int(status))

    def close(self):
        """Terminate and free the instance, and remove the extracted FMU."""
        if self.slave is not None:
            self.slave.terminate()
            self.slave.freeInstance()
            self.slave = None
        if self._owned:
            shutil.rmtree(self._directory, ignore_errors=True)


class FmuPlant:
    """The vessel and its thrusters backed by the plant FMU (``aff export-plant``), run by fmpy.

    It is both the ``plant`` and the ``actuators`` of
    ``aff.verify.simulation.vessel.simulate_design``: ``force`` reads tau, ``command`` sets the
    thrusters' commands, ``advance`` sets the load of the sample and calls ``fmi2DoStep``.
    The FMU holds the load over each sample (``aff.design.export.plant``): give it a load
    constant over each sample to compare with the simulator's plant.

    Parameters
    ----------
    fmu : path-like
        NAME.fmu of ``aff export-plant``.
    load : callable
        times -> loads (..., 3) [N, N, N m], as ``PrescribedLoadPlant`` takes it.
    times : (n + 1,) ndarray
        The sample instants [s].
    eta_start : (3,) array_like
        The pose at the start [m, m, rad] (the FMU's parameters).
    """

    def __init__(self, fmu, load, times, eta_start, instance_name="plant"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.description = read_model_description(str(fmu))
        self._directory = extract(str(fmu))
        references = {v.name: v.valueReference for v in self.description.modelVariables}
        thrusters = sum(name.endswith("].thrust_command") for name in references)
        self._thrust_command = [references[f"thruster[{i}].thrust_command"]
                                for i in range(1, thrusters + 1)]
        self._angle_command = [references[f"thruster[{i}].angle_command"]
                               for i in range(1, thrusters + 1)]
        self._load = [references[f"load.{axis}"] for axis in "XYN"]
        self._tau = [references[f"tau.{axis}"] for axis in "XYN"]
        self._nu_dot = [references[f"nu_dot.{axis}"] for axis in "uvr"]
        self._pose = ([references[f"eta.{axis}"] for axis in ("x", "y", "psi")]
                      + [references[f"nu.{axis}"] for axis in "uvr"])
        self.step_size = float(self.description.defaultExperiment.stepSize)
        self.times, self._loads = np.asarray(times, dtype=float), load(np.asarray(times))
        if not np.allclose(np.diff(self.times), self.step_size, rtol=1e-12, atol=0.0):
            raise ValueError(f"the samples are not the plant FMU's {self.step_size:g} s apart")
        slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self._directory,
                          modelIdentifier=self.description.coSimulation.modelIdentifier,
                          instanceName=instance_name)
        slave.instantiate()
        slave.setupExperiment(startTime=float(self.times[0]))
        slave.enterInitializationMode()
        slave.setReal([references[f"eta_start.{axis}"] for axis in ("x", "y", "psi")],
                      [float(v) for v in eta_start])
        slave.exitInitializationMode()
        self.slave = slave

    def force(self):
        """tau [N, N, N m] the thrusters produce now."""
        return np.array(self.slave.getReal(self._tau))

    def acceleration(self, k):
        """nu' [m/s^2, m/s^2, rad/s^2] at sample k, under the load of that sample."""
        self.slave.setReal(self._load, [float(v) for v in self._loads[k]])
        return np.array(self.slave.getReal(self._nu_dot))

    def command(self, order):
        """Set each thruster's commanded thrust [N] and angle [rad] (held over the sample)."""
        self.slave.setReal(self._thrust_command, [float(v) for v in order.thrust])
        self.slave.setReal(self._angle_command, [float(v) for v in order.angle])

    def stage_forces(self, dt, stages):
        """Nothing: the FMU moves its thrusters itself within ``advance``."""
        return None

    def load_now(self, k):
        """d(t_k) [N, N, N m]."""
        return self._loads[k]

    def advance(self, k, eta, nu, tau_stages):
        """(eta, nu) at t_{k+1}: one ``fmi2DoStep`` of a sample, the load of sample k held.

        Raises
        ------
        ValueError
            If (eta, nu) is not the FMU's state (the plant is advanced out of turn).
        """
        state = np.array(self.slave.getReal(self._pose))
        if not np.array_equal(state, np.concatenate([eta, nu])):
            raise ValueError(f"sample {k}: (eta, nu) is not the plant FMU's state")
        self.slave.setReal(self._load, [float(v) for v in self._loads[k]])
        self.slave.doStep(currentCommunicationPoint=float(self.times[k]),
                          communicationStepSize=self.step_size)
        state = np.array(self.slave.getReal(self._pose))
        return state[:3], state[3:]

    def loads(self):
        """(n + 1, 3) d at the sample instants."""
        return self._loads

    def close(self):
        """Terminate and free the instance, and remove the extracted FMU."""
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self._directory, ignore_errors=True)
