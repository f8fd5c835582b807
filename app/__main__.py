from sdfc.cli.main import entry

entry()
