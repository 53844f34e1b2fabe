"""Reinforcement learning on the lizard tasks (the ``rl`` extra: Stable-Baselines3, Shimmy).

Modules: :mod:`.algorithms` (the trainers and their settings), :mod:`.trainer`
(``lizard-mj train``), :mod:`.policy` (a trained policy's folder and its episodes),
:mod:`.motion` (the learned waist and tail motion as sines), :mod:`.study` (three seeds on
``undulate`` beside the reference policies: ``make learn``).
"""

#: What to install for the learning commands and the Gymnasium ids.
RL_EXTRA_HINT = "install the learning extra: pip install 'lizard-mj[rl]'"
