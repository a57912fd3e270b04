"""What the learning controllers (DPC, MPC-CL, RLC) share: the policy's inputs (:mod:`~lbcx.learning.features`),
each trainer's settings as a schema (:mod:`~lbcx.learning.trainers`), and the epoch loop, validation and
plateau rule (:mod:`~lbcx.learning.training`).  The Gymnasium environments RLC samples are :mod:`lbcx.envs`."""
