"""The project's interfaces cross between separate OS processes over real DDS (Fast DDS).

Each side is its own Python process (scripts in test/foundation/), in this test's own
ROS_DOMAIN_ID; every wait has a timeout.
"""

from __future__ import annotations

import itertools
import json
import os
from pathlib import Path

import domain_coordinator
import pytest

SCRIPTS = Path(__file__).resolve().parent / 'foundation'
TIMEOUT = 20.0  # generous: the CPU is shared; a healthy exchange takes well under 1 s


def responses(process) -> list[dict]:
    return [json.loads(line[len('RESPONSE '):]) for line in process.lines
            if line.startswith('RESPONSE ')]


def messages(process) -> list[dict]:
    return [json.loads(line[len('MESSAGE '):]) for line in process.lines
            if line.startswith('MESSAGE ')]


def test_each_test_has_its_own_domain(ros_domain_id, ros_env):
    assert 1 <= ros_domain_id <= 100
    assert os.environ['ROS_DOMAIN_ID'] == ros_env['ROS_DOMAIN_ID'] == str(ros_domain_id)
    # While this test holds its domain, no concurrent reservation can get it.
    with pytest.raises(RuntimeError, match='unique ROS domain ID'):
        with domain_coordinator.domain_id(selector=lambda: ros_domain_id):
            pass


def test_service_request_and_response_cross_processes(spawn_python, ros_domain_id):
    server = spawn_python(SCRIPTS / 'advice_server.py')
    ready = server.wait_for_line(r'^READY domain=(\d+) pid=(\d+)$', TIMEOUT)
    assert int(ready.group(1)) == ros_domain_id

    client = spawn_python(SCRIPTS / 'advice_client.py', 'robot_1', '1234', '0.5,1.5', str(TIMEOUT))
    assert client.wait(TIMEOUT + 10) == 0, client.output
    (answer,) = responses(client)
    assert answer['domain'] == ros_domain_id
    assert answer['adviser'] == f'server-{server.pid}' != f'server-{client.pid}'
    assert answer['client_pid'] == client.pid != server.pid
    assert answer['success'] is True and answer['error'] == ''
    assert answer['preferences'] == pytest.approx([1.234, 2.234, 3.234, 4.234])
    assert answer['confidence'] == pytest.approx(0.34)
    assert answer['known'] is True
    assert answer['q_sum'] == pytest.approx(2.0)

    # A refused request crosses too, and the server keeps serving afterwards.
    refused = spawn_python(SCRIPTS / 'advice_client.py', '', '7', '', str(TIMEOUT))
    assert refused.wait(TIMEOUT + 10) == 0, refused.output
    (answer,) = responses(refused)
    assert answer['success'] is False and 'requester' in answer['error']
    again = spawn_python(SCRIPTS / 'advice_client.py', 'robot_2', '7', '', str(TIMEOUT))
    assert again.wait(TIMEOUT + 10) == 0, again.output
    (answer,) = responses(again)
    assert answer['success'] is True and answer['known'] is False
    assert answer['confidence'] == pytest.approx(0.07)
    assert server.popen.poll() is None, server.output


def test_publish_subscribe_crosses_processes(spawn_python, ros_domain_id):
    publisher = spawn_python(SCRIPTS / 'preference_publisher.py')
    publisher.wait_for_line(r'^READY ', TIMEOUT)
    subscriber = spawn_python(SCRIPTS / 'preference_subscriber.py', '5', str(TIMEOUT))
    assert int(subscriber.wait_for_line(r'^READY domain=(\d+)', TIMEOUT).group(1)) == ros_domain_id
    assert subscriber.wait(TIMEOUT + 10) == 0, subscriber.output

    received = messages(subscriber)
    assert len(received) == 5
    iterations = [m['iteration'] for m in received]
    assert iterations == sorted(iterations) and len(set(iterations)) == 5
    for message in received:
        i = message['iteration']
        assert message['robot'] == f'pub-{publisher.pid}'
        assert message['subscriber_pid'] == subscriber.pid != publisher.pid
        assert message['run'] == 7 and message['state'] == 1000 + i
        assert message['visits'] == 2 * i
        assert message['preferences'] == pytest.approx([i, i + 0.25, i + 0.5, i + 0.75])
        assert message['confidence'] == pytest.approx((i % 10) / 10)


def test_other_domains_are_not_seen(spawn_python, ros_domain_id):
    # A publisher in another (reserved) domain is up before ours; the subscriber in this
    # test's domain must hear only ours, even after hearing many of our messages.
    candidates = (1 + (ros_domain_id + 49 + k) % 100 for k in itertools.count())
    with domain_coordinator.domain_id(selector=lambda: next(candidates)) as other_domain:
        assert other_domain != ros_domain_id
        stranger = spawn_python(SCRIPTS / 'preference_publisher.py',
                                env={'ROS_DOMAIN_ID': str(other_domain)})
        assert int(stranger.wait_for_line(r'^READY domain=(\d+)', TIMEOUT).group(1)) == (
            other_domain)
        ours = spawn_python(SCRIPTS / 'preference_publisher.py')
        ours.wait_for_line(r'^READY ', TIMEOUT)
        subscriber = spawn_python(SCRIPTS / 'preference_subscriber.py', '20', str(TIMEOUT))
        assert subscriber.wait(TIMEOUT + 10) == 0, subscriber.output
    robots = {m['robot'] for m in messages(subscriber)}
    assert robots == {f'pub-{ours.pid}'}
