//! Plots: image size, colours actually drawn, equal aspect, text present, run-directory plots.

use sph_core::{ParticleKind, Particles, Vector};
use sph_io::{CsvWriter, Frame, FrameWriter, Summary};
use sph_plot::{plot_particles, plot_run_dir, plot_series, ParticlePlotOptions, PlotError, Series};
use std::path::Path;

/// Decoded RGB image.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn load(path: &Path) -> Image {
        let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
        buf.truncate(info.buffer_size());
        Image {
            width: info.width as usize,
            height: info.height as usize,
            rgb: buf,
        }
    }

    fn px(&self, x: usize, y: usize) -> (u8, u8, u8) {
        let k = 3 * (y * self.width + x);
        (self.rgb[k], self.rgb[k + 1], self.rgb[k + 2])
    }

    fn count(&self, colour: (u8, u8, u8)) -> usize {
        self.rgb
            .chunks_exact(3)
            .filter(|c| (c[0], c[1], c[2]) == colour)
            .count()
    }

    /// Bounding box (x0, y0, x1, y1) of strongly coloured pixels with x < x_max.
    fn coloured_bbox(&self, x_max: usize) -> (usize, usize, usize, usize) {
        let mut b = (usize::MAX, usize::MAX, 0, 0);
        for y in 0..self.height {
            for x in 0..x_max {
                let (r, g, bl) = self.px(x, y);
                let (hi, lo) = (r.max(g).max(bl), r.min(g).min(bl));
                if hi - lo > 40 {
                    b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
                }
            }
        }
        b
    }
}

// Ends of matplotlib's viridis map and the boundary grey, as documented.
const VIRIDIS_LOW: (u8, u8, u8) = (68, 1, 84);
const VIRIDIS_HIGH: (u8, u8, u8) = (253, 231, 37);
const GREY: (u8, u8, u8) = (160, 160, 160);

/// A unit square of 11 x 11 fluid particles (pressure = x) inside nothing, plus a wall row.
fn square_frame(with_wall: bool) -> Frame {
    let mut p = Particles::<f64, 2>::new();
    for i in 0..11 {
        for j in 0..11 {
            let x = Vector::<f64, 2>::new(i as f64 * 0.1, j as f64 * 0.1);
            p.push(x, Vector::zeros(), 1000.0, 10.0, ParticleKind::Fluid);
            let n = p.len();
            p.pressure[n - 1] = 100.0 * i as f64;
        }
    }
    if with_wall {
        for i in 0..11 {
            let x = Vector::<f64, 2>::new(i as f64 * 0.1, -0.1);
            p.push(x, Vector::zeros(), 1000.0, 10.0, ParticleKind::Boundary);
            let n = p.len();
            // A huge wall pressure must not stretch the colour range.
            p.pressure[n - 1] = 1e9;
        }
    }
    Frame::from_particles(&p, 0.125)
}

#[test]
fn particle_plot_size_colours_and_text() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sub").join("p.png");
    let opts = ParticlePlotOptions {
        width: 900,
        height: 600,
        ..Default::default()
    };
    plot_particles(&square_frame(true), "pressure", &out, &opts).unwrap();
    let img = Image::load(&out);
    assert_eq!((img.width, img.height), (900, 600));
    // Lowest (x = 0) and highest (x = 1) pressures are drawn with the ends of the map, which
    // would not happen if the wall's 1e9 Pa entered the range; walls are grey.
    assert!(img.count(VIRIDIS_LOW) > 50, "no low-end colour");
    assert!(img.count(VIRIDIS_HIGH) > 50, "no high-end colour");
    assert!(img.count(GREY) > 50, "no grey wall particles");
    // The title row holds dark text pixels (the embedded font works).
    let dark_in_title = (0..30)
        .flat_map(|y| (0..img.width).map(move |x| (x, y)))
        .filter(|&(x, y)| img.px(x, y).0 < 80)
        .count();
    assert!(dark_in_title > 100, "no title text drawn");
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(out.parent().unwrap()).unwrap().collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn particle_plot_has_equal_aspect() {
    let dir = tempfile::tempdir().unwrap();
    for (w, h) in [(1200, 500), (500, 900)] {
        let out = dir.path().join(format!("sq_{w}x{h}.png"));
        let opts = ParticlePlotOptions {
            width: w,
            height: h,
            point_radius: Some(3),
            ..Default::default()
        };
        plot_particles(&square_frame(false), "pressure", &out, &opts).unwrap();
        let img = Image::load(&out);
        // Only the plot, not the colour bar (the right-most 140 pixels or a quarter).
        let bar = 140.min(w / 4) as usize;
        let (x0, y0, x1, y1) = img.coloured_bbox(img.width - bar);
        let (bw, bh) = ((x1 - x0) as f64, (y1 - y0) as f64);
        assert!(
            (bw / bh - 1.0).abs() < 0.03,
            "square drawn as {bw} x {bh} px in a {w}x{h} image"
        );
    }
}

#[test]
fn particle_plot_errors() {
    let dir = tempfile::tempdir().unwrap();
    let frame = square_frame(false);
    let out = dir.path().join("x.png");
    match plot_particles(&frame, "vorticity", &out, &Default::default()) {
        Err(PlotError::UnknownField { field, available }) => {
            assert_eq!(field, "vorticity");
            assert!(available.contains(&"pressure".to_string()));
        }
        other => panic!("expected UnknownField, got {other:?}"),
    }
    let tiny = ParticlePlotOptions {
        width: 10,
        ..Default::default()
    };
    let err = plot_particles(&frame, "speed", &out, &tiny).unwrap_err();
    assert!(err.to_string().contains("x.png"), "{err}");
    let err = plot_particles(
        &frame,
        "speed",
        &dir.path().join("x.jpg"),
        &Default::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("x.jpg"), "{err}");
    assert!(!out.exists());
    // A vector field is plotted by magnitude; an empty frame still gives an image.
    plot_particles(&frame, "velocity", &out, &Default::default()).unwrap();
    let empty = Frame::from_particles(&Particles::<f64, 3>::new(), 0.0);
    plot_particles(&empty, "pressure", &out, &Default::default()).unwrap();
    assert_eq!(Image::load(&out).width, 1200);
}

#[test]
fn series_plot_draws_every_series() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.png");
    let line: Vec<(f64, f64)> = (0..100).map(|k| (k as f64, (k as f64).sqrt())).collect();
    let mut marks: Vec<(f64, f64)> = (0..10).map(|k| (10.0 * k as f64, k as f64)).collect();
    marks.push((f64::NAN, 1.0)); // skipped, not fatal
    plot_series(
        &out,
        "Front",
        "T",
        "Z",
        &[Series::line("sim", line), Series::markers("exp", marks)],
    )
    .unwrap();
    let img = Image::load(&out);
    let (sw, sh) = sph_plot::SERIES_SIZE;
    assert_eq!((img.width, img.height), (sw as usize, sh as usize));
    // tab10 blue (first series) and orange (second series).
    assert!(img.count((31, 119, 180)) > 100);
    assert!(img.count((255, 127, 14)) > 100);
}

/// The legend never hides a point: with a point in each of the four corners (no corner free
/// for it) it goes beside the chart, so each series' colour shows as fully as a lone series'
/// does, its marker and its legend glyph (exact colours: a legend over a marker blends it
/// with the legend's background, and that series then counts about half).
#[test]
fn a_legend_never_hides_a_point() {
    let dir = tempfile::tempdir().unwrap();
    let draw = |name: &str, series: &[Series]| {
        let out = dir.path().join(name);
        plot_series(&out, "Corners", "x", "y", series).unwrap();
        Image::load(&out)
    };
    let lone = draw("lone.png", &[Series::markers("a", vec![(0.5, 0.5)])]);
    let glyph_and_marker = lone.count((31, 119, 180));
    assert!(glyph_and_marker > 40, "{glyph_and_marker}");
    let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
    let series: Vec<Series> = corners
        .iter()
        .enumerate()
        .map(|(k, &p)| Series::markers(format!("series {k}"), vec![p]))
        .collect();
    let img = draw("corners.png", &series);
    let (sw, sh) = sph_plot::SERIES_SIZE;
    assert_eq!((img.width, img.height), (sw as usize, sh as usize));
    for (k, rgb) in [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40)]
        .into_iter()
        .enumerate()
    {
        let n = img.count(rgb);
        assert_eq!(
            n, glyph_and_marker,
            "series {k}: {n} pixels of its colour, a lone series {glyph_and_marker}"
        );
    }
}

/// A small run directory as the solver writes it.
fn synthetic_run(dir: &Path, dam_break: bool) {
    let mut w = FrameWriter::create(dir).unwrap();
    for k in 0..7 {
        w.write(&square_frame(true).clone_with_time(k as f64 * 0.1))
            .unwrap();
    }
    let mut c = CsvWriter::create(dir.join("front.csv"), &["t", "front"]).unwrap();
    for k in 0..20 {
        c.write_row(&[k as f64 * 0.01, 0.05 + 0.01 * k as f64])
            .unwrap();
    }
    let mut c =
        CsvWriter::create(dir.join("hydrostatic.csv"), &["t", "p_bottom", "level"]).unwrap();
    c.write_row(&[0.0, 0.0, 0.9]).unwrap();
    c.write_row(&[1.0, 900.0, 0.9]).unwrap();
    let mut s = Summary {
        scene: "dam_break".into(),
        dimension: 2,
        ..Default::default()
    };
    if dam_break {
        s.set_extra("column_width", 0.05715);
        s.set_extra("gravity", 9.81);
    }
    s.write(dir).unwrap();
}

trait WithTime {
    fn clone_with_time(&self, t: f64) -> Frame;
}
impl WithTime for Frame {
    fn clone_with_time(&self, t: f64) -> Frame {
        let mut f = self.clone();
        f.time = t;
        f
    }
}

#[test]
fn run_dir_writes_the_expected_files() {
    let dir = tempfile::tempdir().unwrap();
    synthetic_run(dir.path(), true);
    let written = plot_run_dir(dir.path()).unwrap();
    let mut names: Vec<String> = written
        .iter()
        .map(|p| {
            assert!(p.starts_with(dir.path().join("plots")));
            assert!(std::fs::metadata(p).unwrap().len() > 1000);
            p.file_name().unwrap().to_str().unwrap().to_string()
        })
        .collect();
    names.sort();
    // 7 frames at t = 0, 0.1, ..., 0.6: targets 0, 0.2, 0.4, 0.6 pick frames 0, 2, 4, 6.
    let expected = [
        "front_front.png",
        "front_martin_moyce.png",
        "hydrostatic_level.png",
        "hydrostatic_p_bottom.png",
        "pressure_frame_00000.png",
        "pressure_frame_00002.png",
        "pressure_frame_00004.png",
        "pressure_frame_00006.png",
        "speed_frame_00000.png",
        "speed_frame_00002.png",
        "speed_frame_00004.png",
        "speed_frame_00006.png",
    ];
    assert_eq!(names, expected);
}

#[test]
fn run_dir_without_dam_break_values_skips_the_reference_plot() {
    let dir = tempfile::tempdir().unwrap();
    synthetic_run(dir.path(), false);
    let written = plot_run_dir(dir.path()).unwrap();
    assert_eq!(written.len(), 11);
    assert!(!dir.path().join("plots/front_martin_moyce.png").exists());
}

#[test]
fn run_dir_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let err = plot_run_dir(dir.path()).unwrap_err().to_string();
    assert!(err.contains("summary.json"), "{err}");

    synthetic_run(dir.path(), true);
    std::fs::write(dir.path().join("decay.csv"), "t,e\n0,1\n0.1,x\n").unwrap();
    let err = plot_run_dir(dir.path()).unwrap_err().to_string();
    assert!(err.contains("decay.csv:3"), "{err}");
    std::fs::remove_file(dir.path().join("decay.csv")).unwrap();

    let mut s = Summary::read(dir.path()).unwrap();
    s.set_extra("gravity", -9.81);
    s.write(dir.path()).unwrap();
    let err = plot_run_dir(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("summary.json") && err.contains("gravity"),
        "{err}"
    );

    let empty = tempfile::tempdir().unwrap();
    Summary::default().write(empty.path()).unwrap();
    let err = plot_run_dir(empty.path()).unwrap_err().to_string();
    assert!(err.contains("nothing to plot"), "{err}");
}

#[test]
fn embedded_reference_matches_the_published_table() {
    let t = sph_plot::martin_moyce_front().unwrap();
    assert_eq!(t.header, ["T", "Z"]);
    assert_eq!(t.rows.len(), 16);
    // First measured point and last point of Martin & Moyce (1952) Table 2, n² = 2.
    assert_eq!(t.rows[1], vec![0.41, 1.11]);
    assert_eq!(t.rows[15], vec![3.33, 4.11]);
    assert!(sph_plot::MARTIN_MOYCE_FRONT_CSV.starts_with("# Martin & Moyce (1952)"));
}
