"""The test-only hooks of the extension module: absent from the published wheel, and, in a build
with the `test-hooks` feature (`.ci/test` makes one and sets FURUTA_TEST_HOOKS=1), the check that
a Rust panic becomes a Python exception without harming the interpreter."""

import os

import pytest

import furuta

EXPECT_HOOKS = os.environ.get("FURUTA_TEST_HOOKS") == "1"


def test_the_published_module_has_no_test_hooks():
    if EXPECT_HOOKS:
        pytest.skip("this run tests a build with the test-hooks feature")
    assert not hasattr(furuta._furuta, "_panic_for_test")
    assert "_panic_for_test" not in dir(furuta)


def test_a_panic_becomes_an_exception():
    hook = getattr(furuta._furuta, "_panic_for_test", None)
    if hook is None:
        if EXPECT_HOOKS:
            pytest.fail("FURUTA_TEST_HOOKS=1 but the module was built without the test-hooks feature")
        pytest.skip("the published module has no test hooks (see test_the_published_module_has_no_test_hooks)")
    with pytest.raises(RuntimeError, match="internal error in furuta: boom"):
        hook("boom")
    # The interpreter and the module still work.
    assert furuta.Model("conventional").energy([1, 0, 0, -1], [0, 0, 0, 0]) < 0
