"""Size limits: values beyond them would exhaust memory or time before doing anything
useful, so the spec and the command line refuse them with the limit in the rule."""

MAX_ENVS = 65_536  # simulations at once
MAX_STEPS = 10**12  # decisions of a training
MAX_SEED = 2**32 - 1  # numpy's seeds are 0 .. 2**32 - 1
MAX_LAYER = 4_096  # units of a hidden layer
MAX_LAYERS = 16
MAX_BATCH = 2**24  # decisions of a minibatch or a buffer
MAX_EPOCHS = 1_000
MAX_FRAMES = 64  # frames of a rendered strip
MIN_SIM_DT = 1e-4  # s: finer physics steps do not make a character simulate better
