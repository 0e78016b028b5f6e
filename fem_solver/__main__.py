from cosim_common.solver_cli import exit_now

from .cli import main

exit_now(main())
