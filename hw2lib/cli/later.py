"""Commands whose problem has not been built yet: they say so instead of failing obscurely."""

HELP = "not yet built"

PLANNED = {
}


def help_for(name: str) -> str:
    return f"{PLANNED.get(name, name)}: not yet built"


def add_arguments_for(name, parser):
    parser.add_argument("rest", nargs="*", help="ignored until this command is built")
    parser.set_defaults(_later=name)


def run(args) -> dict:
    name = args._later
    return {"command": name, "status": "not yet built",
            "message": f"`hw2 {name}` belongs to {PLANNED.get(name, name)}, which is not built yet.",
            "exit_status": 3}
