"""The run key on the command line: key files, their mode, and the options around them."""

import pytest

from swarmpc.cli import main

KEY_HEX = bytes(range(32)).hex()


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "run.key"
    path.write_text(KEY_HEX + "\n")
    path.chmod(0o600)
    return path


def _run(tmp_path, *flags):
    return ["run", "example1-circle-cgwo-v1", "--out", str(tmp_path / "o"), "-q", *flags]


@pytest.mark.parametrize("flag", ["--key-file", "--zenoh-config"])
def test_network_options_need_the_zenoh_transport(tmp_path, capsys, key_file, flag):
    assert main(_run(tmp_path, flag, str(key_file))) == 2
    err = capsys.readouterr().err
    assert f"{flag}: only with --transport zenoh" in err and not (tmp_path / "o").exists()


def test_hand_started_agents_need_a_key_file_and_the_world_says_how_to_make_one(
    tmp_path, capsys
):
    assert main(_run(tmp_path, "--transport", "zenoh", "--external", "uav3")) == 2
    err = capsys.readouterr().err
    assert "--external uav3" in err and "secrets.token_hex(32)" in err and "umask 077" in err
    assert "--key-file" in err and "Traceback" not in err and not (tmp_path / "o").exists()


def test_a_key_file_others_may_read_is_refused_by_the_world_and_the_agent(
    tmp_path, capsys, key_file
):
    key_file.chmod(0o644)
    assert main(_run(tmp_path, "--transport", "zenoh", "--key-file", str(key_file))) == 2
    err = capsys.readouterr().err
    assert "mode 0644, expected 0600" in err and "chmod 600" in err
    agent = ["agent", "example1-circle-cgwo-v1", "--uav", "uav1", "--connect", "tcp/127.0.0.1:9"]
    assert main([*agent, "--key-file", str(key_file)]) == 2
    assert "expected 0600" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_an_agent_needs_exactly_one_key_source(capsys, key_file):
    agent = ["agent", "example1-circle-cgwo-v1", "--uav", "uav1", "--connect", "tcp/127.0.0.1:9"]
    assert main(agent) == 2
    err = capsys.readouterr().err
    assert "--key-file" in err and "secrets.token_hex(32)" in err
    assert main([*agent, "--key-file", str(key_file), "--key-fd", "0"]) == 2
    assert "not both" in capsys.readouterr().err


def test_a_malformed_key_file_is_refused(tmp_path, capsys, key_file):
    key_file.write_text("not a key\n")
    assert main(_run(tmp_path, "--transport", "zenoh", "--key-file", str(key_file))) == 2
    assert "64 hex digits" in capsys.readouterr().err


def test_a_missing_zenoh_config_is_an_input_error(tmp_path, capsys):
    missing = tmp_path / "missing.json5"
    pytest.importorskip("zenoh")
    assert main(_run(tmp_path, "--transport", "zenoh", "--zenoh-config", str(missing))) == 2
    err = capsys.readouterr().err
    assert f"--zenoh-config {missing}" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
