from fle.cli import entry

entry()
