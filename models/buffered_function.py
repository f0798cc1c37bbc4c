"""CasADi functions called from numpy with little overhead, through a FunctionBuffer.

A plain call converts every numpy argument to a CasADi matrix and every
result back, tens of microseconds per call; a simulation that calls the
vessel model a few times per sample spends most of its time there.
``Function.buffer()`` evaluates into fixed arrays instead, a few microseconds.
"""

import numpy as np


class BufferedFunction:
    """A CasADi function with dense inputs and outputs, evaluated through fixed buffers.

    Parameters
    ----------
    function : casadi.Function

    Raises
    ------
    ValueError
        If an input or output is sparse (the buffers hold dense column-major data).
    """

    def __init__(self, function):
        shapes_in = [function.size_in(i) for i in range(function.n_in())]
        shapes_out = [function.size_out(i) for i in range(function.n_out())]
        if any(function.nnz_in(i) != rows * columns for i, (rows, columns) in
               enumerate(shapes_in)) or any(function.nnz_out(i) != rows * columns
                                            for i, (rows, columns) in enumerate(shapes_out)):
            raise ValueError(f"{function.name()}: every input and output must be dense")
        self.function = function
        self._inputs = [np.zeros(rows * columns) for rows, columns in shapes_in]
        self._outputs = [np.zeros(rows * columns) for rows, columns in shapes_out]
        self._shapes_out = shapes_out
        self._buffer, self._evaluate = function.buffer()
        for index, array in enumerate(self._inputs):
            self._buffer.set_arg(index, memoryview(array))
        for index, array in enumerate(self._outputs):
            self._buffer.set_res(index, memoryview(array))

    def __call__(self, *args):
        """Evaluate; column vectors come back as 1-D arrays, matrices in their shape (copies)."""
        for buffer, value in zip(self._inputs, args, strict=True):
            buffer[:] = value if np.ndim(value) < 2 else np.ravel(value, order="F")
        self._evaluate()
        return tuple(output.copy() if columns == 1 else
                     output.reshape((rows, columns), order="F").copy()
                     for output, (rows, columns) in zip(self._outputs, self._shapes_out))

    def __deepcopy__(self, memo):
        """The function itself: it keeps nothing between calls (each call fills every input
        and copies every output), so copies of what holds it may share it."""
        return self
