"""agr-plan: active goal recognition as contingent planning.

Pipeline (DESIGN §8, imports flow one way down this list): ``pddl`` (read
and merge the inputs) → ``task`` (compact grounded task) → ``compile``
(P_AGR) → ``contingent`` (AND-OR search, plan trees) → ``pomdp`` /
``evaluate`` / ``viz`` → ``cli``.
"""

__version__ = "0.1.0"
