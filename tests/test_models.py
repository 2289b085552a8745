"""The three models: Table 1 parameter counts, shapes, masking, and that they can learn."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F
from torch import Tensor

from rootmotion.models import MODELS, available, build, count_parameters
from rootmotion.models.attention import RootAttention, literal_forward
from rootmotion.models.cnn import RootUNet
from rootmotion.models.gru import RootGRU

PAPER_COUNTS = {"attention": 153_475, "gru": 616_067, "cnn": 167_746_819}
MASKABLE = ["attention", "gru"]


def meta_count(name: str, in_features: int, window: int = 256, **options) -> int:
    """Parameter count without allocating (the 168M CNN included)."""
    with torch.device("meta"):
        return count_parameters(build(name, in_features, window, **options))


def padded_batch(
    in_features: int, n: int = 24, lengths: tuple[int, ...] = (24, 15, 9)
) -> tuple[Tensor, Tensor]:
    """Random features and a mask with the given clip lengths, padding at the end."""
    generator = torch.Generator().manual_seed(0)
    features = torch.randn(len(lengths), n, in_features, generator=generator)
    mask = torch.arange(n)[None, :] < torch.tensor(lengths)[:, None]
    return features, mask


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """These tensors are tiny: a second thread only adds sync cost, 100x on a busy 2-core box."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def paper_cnn() -> RootUNet:
    torch.manual_seed(0)
    return build("cnn", 165).eval()


def test_registry() -> None:
    assert available() == ["attention", "cnn", "gru"]
    assert MODELS == {"attention": RootAttention, "cnn": RootUNet, "gru": RootGRU}
    with pytest.raises(KeyError, match="known models: attention, cnn, gru"):
        build("transformer", 165)


@pytest.mark.parametrize("name", ["attention", "gru"])
def test_paper_parameter_counts(name: str) -> None:
    assert count_parameters(build(name, 165)) == PAPER_COUNTS[name]


def test_paper_parameter_count_cnn(paper_cnn: RootUNet) -> None:
    assert count_parameters(paper_cnn) == PAPER_COUNTS["cnn"]


@pytest.mark.parametrize("in_features", [151, 144])
def test_parameter_counts_scale_with_joints(in_features: int) -> None:
    assert meta_count("attention", in_features) == 128 * in_features + 132_355
    assert meta_count("gru", in_features) == 128 * in_features + 594_947
    assert meta_count("cnn", in_features) == 512 * in_features + 167_662_339
    joints = (in_features + 3) // 7
    if 7 * joints - 3 == in_features:
        assert meta_count("attention", in_features) == 896 * joints + 131_971
        assert meta_count("gru", in_features) == 896 * joints + 594_563
        assert meta_count("cnn", in_features) == 3_584 * joints + 167_660_803


def test_parameter_counts_other_skeleton_table() -> None:
    assert meta_count("attention", 144) == 150_787
    assert meta_count("gru", 151) == 614_275
    assert meta_count("cnn", 144) == 167_736_067


@pytest.mark.parametrize("window, count", [(64, 67_075_331), (128, 117_411_075), (512, 218_082_563)])
def test_cnn_depth_follows_window(window: int, count: int) -> None:
    assert meta_count("cnn", 165, window) == count


def test_window_does_not_change_attention_or_gru() -> None:
    for name in MASKABLE:
        assert meta_count(name, 165, 64) == PAPER_COUNTS[name]


@pytest.mark.parametrize("window", [0, 1, 3, 100, 255])
def test_cnn_rejects_bad_window(window: int) -> None:
    with pytest.raises(ValueError, match="power of two"):
        RootUNet(165, window)


def test_cnn_rejects_sequence_longer_than_window() -> None:
    with pytest.raises(ValueError, match="window=16"):
        RootUNet(8, 16, ngf=4, max_channels=8)(torch.zeros(1, 17, 8))


@pytest.mark.parametrize("name", ["attention", "gru", "cnn"])
def test_config_rebuilds_the_model(name: str) -> None:
    model = build(name, 144, 16, negative_slope=0.1)
    rebuilt = build(name, **model.config())
    assert rebuilt.config() == model.config()
    assert (model.in_features, model.window) == (144, 16)
    rebuilt.load_state_dict(model.state_dict())


@pytest.mark.parametrize("name", MASKABLE)
def test_output_shape(name: str) -> None:
    features, mask = padded_batch(165)
    model = build(name, 165)
    assert model(features, mask).shape == (3, 24, 3)
    assert model(features).shape == (3, 24, 3)


def test_output_shape_paper_cnn(paper_cnn: RootUNet) -> None:
    features, mask = padded_batch(165, n=40, lengths=(40, 33))
    with torch.no_grad():
        assert paper_cnn(features, mask).shape == (2, 40, 3)
        full = torch.randn(1, 256, 165)
        assert paper_cnn(full).shape == (1, 256, 3)


@pytest.mark.parametrize("name", MASKABLE)
def test_padding_does_not_leak_into_valid_frames(name: str) -> None:
    torch.manual_seed(0)
    model = build(name, 20, 32, hidden=32)
    features, mask = padded_batch(20)
    outputs = []
    for fill in (0.0, 1e3, -7.5):
        garbage = features.masked_fill(~mask[..., None], fill)
        garbage[2, 9:] += torch.randn(15, 20)
        outputs.append(model(garbage, mask))
    for other in outputs[1:]:
        torch.testing.assert_close(other[mask], outputs[0][mask], atol=1e-5, rtol=1e-5)
    # A padded clip gives the same valid frames as the clip run alone.
    alone = model(features[2:, :9])
    torch.testing.assert_close(outputs[0][2, :9], alone[0], atol=1e-5, rtol=1e-5)


def test_cnn_output_ignores_padding_contents() -> None:
    model = RootUNet(20, 32, ngf=8, max_channels=32)
    features, mask = padded_batch(20)
    zeroed = model(features.masked_fill(~mask[..., None], 0.0))
    garbage = model(features.masked_fill(~mask[..., None], 50.0), mask)
    torch.testing.assert_close(garbage, zeroed)


def test_small_cnn_forward_backward() -> None:
    model = RootUNet(165, 16)
    assert len(model.down) == len(model.up) == 4
    features, mask = padded_batch(165, n=16, lengths=(16, 11))
    out = model(features, mask)
    assert out.shape == (2, 16, 3)
    out.square().mean().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())


def test_smallest_cnn_window() -> None:
    model = RootUNet(7, 2)
    assert model(torch.randn(3, 2, 7)).shape == (3, 2, 3)
    assert model(torch.randn(3, 1, 7)).shape == (3, 1, 3)


def test_cnn_dropout_only_on_the_middle_levels() -> None:
    model = RootUNet(6, 64, ngf=4, max_channels=16, dropout=0.5)
    assert model._up_dropout == [0.0, 0.0, 0.0, 0.0, 0.5, 0.0]
    x = torch.randn(2, 64, 6)
    assert not torch.equal(model(x), model(x))
    model.eval()
    assert torch.equal(model(x), model(x))


@pytest.mark.parametrize("masked", ["padded at the end", "holes", None])
def test_attention_matches_module_reference(masked: str | None) -> None:
    """Also with full and padded windows in one batch, which the model runs apart."""
    torch.manual_seed(0)
    model = build("attention", 165, 32)
    features, mask = padded_batch(165)
    if masked == "holes":
        mask[1, 3:6] = False
    mask = mask if masked else None
    expected = literal_forward(model, features, mask)
    real = slice(None) if mask is None else mask  # padded frames' outputs are not defined
    torch.testing.assert_close(model(features, mask)[real], expected[real], atol=1e-5, rtol=1e-5)


def test_attention_longer_than_window() -> None:
    model = RootAttention(10, 8, hidden=16, heads=2)
    features, mask = padded_batch(10, n=12, lengths=(12, 5))
    assert model(features, mask).shape == (2, 12, 3)


def test_gru_backward_direction_starts_at_last_valid_frame() -> None:
    torch.manual_seed(0)
    model = RootGRU(10, 16, hidden=8, repeats=1)
    features, mask = padded_batch(10, n=12, lengths=(12, 5))
    embedded = F.leaky_relu(model.embed(features[1:, :5]), model.negative_slope)
    both, _ = model.grus[0](embedded)
    expected = model.out(F.leaky_relu(F.layer_norm(embedded + both[..., :8] + both[..., 8:], (8,)), 0.2))
    torch.testing.assert_close(model(features, mask)[1:, :5], expected)


@pytest.mark.parametrize(
    "name, options",
    [("attention", {}), ("gru", {"hidden": 64}), ("cnn", {"ngf": 16, "max_channels": 128})],
)
def test_overfits_a_tiny_batch(name: str, options: dict) -> None:
    torch.manual_seed(0)
    model = build(name, 30, 32, **options)
    features, mask = padded_batch(30, n=32, lengths=(32, 20, 27, 32))
    target = torch.randn(4, 32, 3).cumsum(1) * 0.3
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(20):
        loss = (model(features, mask) - target)[mask].square().mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0], losses


@pytest.mark.parametrize("kernel", [1, 15])
def test_step_blend_reads_its_kernel_of_steps_and_rebuilds_from_its_config(kernel: int) -> None:
    from rootmotion.models.blend import StepBlend

    torch.manual_seed(0)
    blend = StepBlend(19, 8, members=2, kernel=kernel).eval()
    features = torch.randn(80, 19)
    changed = features.clone()
    changed[40] += 3.0
    with torch.no_grad():
        moved = (blend(changed) - blend(features)).abs() > 1e-7
        assert moved[40] and not moved[:40 - kernel // 2].any() and not moved[41 + kernel // 2:].any()
        assert moved[40 - kernel // 2:41 + kernel // 2].all()  # every step whose kernel holds the change
        assert torch.allclose(blend(features[None, :])[0], blend(features))  # batched chunks alike
        rebuilt = StepBlend(**blend.config())
        rebuilt.load_state_dict(blend.state_dict())
        assert torch.allclose(rebuilt(features), blend(features))
