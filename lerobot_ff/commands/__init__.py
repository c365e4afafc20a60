"""The arguments of the ``lerobot-ff`` subcommands whose work is heavy to import (LeRobot, torch,
MuJoCo, rerun): ``add_arguments(parser)`` alone, importing none of it, so that ``lerobot-ff SUB
--help`` answers at once. The work runs from its own module (:data:`lerobot_ff.cli.SUBCOMMANDS`)."""
