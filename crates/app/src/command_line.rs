//! A `cellmarch render` command line from [`RenderArgs`]: what the viewer copies,
//! so that the command reproduces its view exactly. Values are written as Rust
//! prints them (the shortest form that parses back to the same number), and
//! only where they differ from the defaults.

use std::path::Path;

use clap::{Args, FromArgMatches, ValueEnum};

use crate::cli::{InputArgs, RenderArgs};

/// The arguments of `cellmarch render` with every default.
pub fn default_render_args() -> RenderArgs {
    let command = RenderArgs::augment_args(clap::Command::new("render"));
    let matches = command.get_matches_from(["render"]);
    RenderArgs::from_arg_matches(&matches).expect("the defaults parse")
}

/// The words after `cellmarch` of a `render` command that draws `args` to `output`.
pub fn render_words(args: &RenderArgs, output: &Path) -> Vec<String> {
    let d = default_render_args();
    let mut w = Words(vec!["render".to_string()]);
    input_words(&mut w, &args.input, &d.input);
    w.value_if("--method", &enum_name(args.method), args.method != d.method);
    w.value_if("--layout", &enum_name(args.layout), args.layout != d.layout);
    w.value_if("--gpu-path", &enum_name(args.gpu_path), args.gpu_path != d.gpu_path);
    w.value_if("--precision", &enum_name(args.precision), args.precision != d.precision);
    w.number_if("--steps", args.steps, args.steps != d.steps);
    w.number_if("--bisection", args.bisection, args.bisection != d.bisection);
    w.number_if("--tolerance", args.tolerance, args.tolerance != d.tolerance);
    w.value_if("--order", &enum_name(args.order), args.order != d.order);
    w.value_if(
        "--depth-mode",
        &enum_name(args.depth_mode),
        args.depth_mode != d.depth_mode,
    );
    w.value_if("--active", &enum_name(args.active), args.active != d.active);
    w.number_if("--samples", args.samples, args.samples != d.samples);
    if let Some(eye) = args.eye {
        w.value_if("--eye", &vec3(eye), true);
    }
    if let Some(target) = args.target {
        w.value_if("--target", &vec3(target), true);
    }
    w.value_if("--up", &vec3(args.up), args.up != d.up);
    w.number_if("--fov", args.fov, args.fov != d.fov);
    w.value_if(
        "--size",
        &format!("{}x{}", args.size.0, args.size.1),
        args.size != d.size,
    );
    if let Some(light) = args.light {
        w.value_if("--light", &vec3(light), true);
    }
    w.value_if("--color", &vec3(args.color), args.color != d.color);
    w.value_if("--background", &vec3(args.background), args.background != d.background);
    w.value_if("--color-by", &args.color_by.word(), args.color_by != d.color_by);
    if let Some(map) = args.color_map {
        w.value_if("--color-map", map.name(), true);
    }
    if let Some([lo, hi]) = args.color_range {
        w.value_if("--color-range", &format!("{lo},{hi}"), true);
    }
    w.number_if("--aa", args.aa, args.aa != d.aa);
    for plane in &args.clip {
        w.value_if("--clip", &plane.map(|v| v.to_string()).join(","), true);
    }
    if let Some(b) = args.clip_box {
        w.value_if("--clip-box", &b.map(|v| v.to_string()).join(","), true);
    }
    w.value_if("--cap-color", &vec3(args.cap_color), args.cap_color != d.cap_color);
    if let Some(crate::cli::Colors(colors)) = &args.colors {
        let each: Vec<String> = colors.iter().map(|&c| vec3(c)).collect();
        w.value_if("--colors", &each.join("/"), true);
    }
    if let Some(crate::cli::Opacities(a)) = &args.opacity {
        w.value_if(
            "--opacity",
            &a.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","),
            true,
        );
    }
    w.flag_if("--outlines", args.outlines);
    let renderer = if args.cpu {
        crate::cli::RendererArg::Cpu
    } else {
        args.renderer
    };
    w.value_if("--renderer", &enum_name(renderer), renderer != d.renderer);
    w.value_if("-o", &output.display().to_string(), true);
    w.0
}

/// The command as one line for a POSIX shell.
pub fn shell_line(words: &[String]) -> String {
    std::iter::once("cellmarch".to_string())
        .chain(words.iter().map(|w| shell_quote(w)))
        .collect::<Vec<_>>()
        .join(" ")
}

fn input_words(w: &mut Words, input: &InputArgs, d: &InputArgs) {
    if let Some(path) = &input.path {
        w.0.push(path.display().to_string());
    }
    if let Some(scene) = &input.scene {
        w.value_if("--scene", scene, true);
    }
    w.number_if("--res", input.res, input.res != d.res);
    if let Some(b) = input.bounds {
        w.value_if("--bounds", &b.map(|v| v.to_string()).join(","), true);
    }
    w.flag_if("--inside-negative", input.inside_negative);
    if !input.iso.is_empty() {
        w.value_if(
            "--iso",
            &input.iso.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(","),
            true,
        );
    }
    if let Some(grid) = &input.grid {
        w.value_if("--grid", grid, true);
    }
    w.number_if("--volume", input.volume, input.volume != d.volume);
    if let Some(fit) = input.fit {
        w.value_if("--fit", &enum_name(fit), true);
    }
    w.number_if(
        "--point-weight",
        input.point_weight,
        input.point_weight != d.point_weight,
    );
    w.number_if(
        "--normal-weight",
        input.normal_weight,
        input.normal_weight != d.normal_weight,
    );
    w.number_if("--smoothness", input.smoothness, input.smoothness != d.smoothness);
    w.number_if("--band", input.band, input.band != d.band);
    w.number_if("--iterations", input.iterations, input.iterations != d.iterations);
}

struct Words(Vec<String>);

impl Words {
    fn value_if(&mut self, flag: &str, value: &str, wanted: bool) {
        if wanted {
            self.0.push(flag.to_string());
            self.0.push(value.to_string());
        }
    }

    fn number_if(&mut self, flag: &str, value: impl ToString, wanted: bool) {
        self.value_if(flag, &value.to_string(), wanted);
    }

    fn flag_if(&mut self, flag: &str, wanted: bool) {
        if wanted {
            self.0.push(flag.to_string());
        }
    }
}

fn vec3(v: [f64; 3]) -> String {
    v.map(|x| x.to_string()).join(",")
}

fn enum_name(v: impl ValueEnum) -> String {
    v.to_possible_value().expect("no skipped values").get_name().to_string()
}

fn shell_quote(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "-_.,/=:+".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command, MethodArg};
    use clap::Parser;
    use proptest::prelude::*;

    fn parse(words: &[String]) -> RenderArgs {
        let cli = Cli::try_parse_from(std::iter::once("cellmarch".to_string()).chain(words.iter().cloned()))
            .unwrap_or_else(|e| panic!("{words:?}: {e}"));
        match cli.command {
            Command::Render(args) => *args,
            _ => panic!("not render"),
        }
    }

    fn without_output(mut args: RenderArgs) -> RenderArgs {
        args.output = None;
        args
    }

    proptest! {
        #[test]
        fn the_command_line_parses_back_to_the_same_settings(
            eye in prop::array::uniform3(-1e3f64..1e3),
            target in prop::array::uniform3(-1.0f64..1.0),
            fov in 1.0f64..170.0,
            steps in 1u32..20000,
            bisection in 0u32..30,
            res in 1u32..600,
            w in 1u32..2000,
            h in 1u32..2000,
            color in prop::array::uniform3(0.0f64..=1.0),
            conventional in any::<bool>(),
            outlines in any::<bool>(),
            iso in -10.0f64..10.0,
            hit_depth in any::<bool>(),
            clip in prop::collection::vec(prop::array::uniform4(-2.0f64..2.0), 0..=6),
            clip_box in prop::option::of(prop::array::uniform3(-2.0f64..0.0)),
            levels in prop::collection::vec((-1.0f64..1.0, prop::array::uniform3(0.0f64..=1.0), 0.0f64..=1.0), 0..4),
        ) {
            let mut args = default_render_args();
            args.input.scene = Some("torus".into());
            args.input.res = res;
            args.input.iso = vec![iso];
            args.eye = Some(eye);
            args.target = Some(target);
            args.fov = fov;
            args.steps = steps;
            args.bisection = bisection;
            args.size = (w, h);
            args.color = color;
            args.outlines = outlines;
            args.clip = clip;
            args.clip_box = clip_box.map(|lo| [lo[0], lo[1], lo[2], 1.0, 1.5, 2.0]);
            args.cap_color = [color[2], color[0], color[1]];
            if levels.len() > 1 {
                args.input.iso = levels.iter().map(|l| l.0).collect();
                args.colors = Some(crate::cli::Colors(levels.iter().map(|l| l.1).collect()));
                args.opacity = Some(crate::cli::Opacities(levels.iter().map(|l| l.2).collect()));
            }
            if conventional {
                args.method = MethodArg::Conventional;
            } else if hit_depth {
                args.depth_mode = crate::cli::DepthArg::Hit;
            }
            let words = render_words(&args, Path::new("out dir/view.png"));
            let back = parse(&words);
            prop_assert_eq!(back.output.as_deref(), Some(Path::new("out dir/view.png")));
            prop_assert_eq!(without_output(back), without_output(args));
        }
    }

    #[test]
    fn defaults_are_left_out_and_odd_words_are_quoted() {
        let mut args = default_render_args();
        args.input.path = Some("my scan's.ply".into());
        let line = shell_line(&render_words(&args, Path::new("view.png")));
        assert_eq!(line, "cellmarch render 'my scan'\\''s.ply' -o view.png");
    }
}
