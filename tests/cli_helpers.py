"""A helper the bad-input tests share: the command line refuses with exit 2 and one line."""

from avic_drake import cli
from avic_drake.errors import EXIT_BAD_INPUT


def refused(capsys, argv: list, *needles: str) -> str:
    """``cli.main(argv)`` exits 2 with one ``avic-drake: error: `` line on stderr that holds
    every needle (no traceback); returns that line."""
    capsys.readouterr()
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_BAD_INPUT, err
    assert len(err) == 1 and err[0].startswith("avic-drake: error: "), err
    assert "Traceback" not in err[0], err
    for needle in needles:
        assert needle in err[0], (needle, err[0])
    return err[0]
