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
        inputs = [np.zeros(rows * columns) for rows, columns in shapes_in]
        outputs = [np.zeros(rows * columns) for rows, columns in shapes_out]
        # each buffer also seen in its shape, column-major: assigning a matrix to that view
        # stores it in CasADi's order, and copying one gives the matrix back
        self._input_views = [array if columns == 1 else array.reshape((rows, columns), order="F")
                             for array, (rows, columns) in zip(inputs, shapes_in)]
        self._output_views = [array if columns == 1 else array.reshape((rows, columns), order="F")
                              for array, (rows, columns) in zip(outputs, shapes_out)]
        self._buffer, self._evaluate = function.buffer()
        for index, array in enumerate(inputs):
            self._buffer.set_arg(index, memoryview(array))
        for index, array in enumerate(outputs):
            self._buffer.set_res(index, memoryview(array))

    def __call__(self, *args):
        """Evaluate; column vectors come back as 1-D arrays, matrices in their shape (copies).

        A column vector may be given 1-D or as a column, a matrix in its shape.
        """
        for view, value in zip(self._input_views, args, strict=True):
            view[...] = value if view.ndim == 2 or np.ndim(value) < 2 else np.ravel(value)
        self._evaluate()
        return tuple(view.copy() for view in self._output_views)

    def __deepcopy__(self, memo):
        """The function itself: it keeps nothing between calls (each call fills every input
        and copies every output), so copies of what holds it may share it."""
        return self
