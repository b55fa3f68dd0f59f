//! Reads the figures' SVG as a reader's eye would: where each text lands (with the font's own
//! advances, not talus's layout code), which legend entries a chart has and how each is drawn.

use std::collections::BTreeMap;

use ab_glyph::{Font, FontRef};

/// A text element: its content and the box it covers on the canvas.
#[derive(Clone, Debug)]
pub struct TextBox {
    pub text: String,
    pub anchor: String,
    pub x: f64,
    pub y: f64,
    /// (left, top, right, bottom) in canvas pixels.
    pub rect: (f64, f64, f64, f64),
}

/// How a legend entry is drawn: its colour, whether its line has gaps, whether it has a dot.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Sample {
    pub color: String,
    pub dashed: bool,
    pub line: bool,
    pub dot: bool,
}

pub struct Svg {
    pub width: f64,
    pub height: f64,
    pub texts: Vec<TextBox>,
    /// Every point of every polyline, in canvas pixels.
    pub points: Vec<(f64, f64)>,
    /// Legend entries: label and sample, legend by legend.
    pub legends: Vec<Vec<(String, Sample)>>,
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    Some(tag[start..start + tag[start..].find('"')?].to_string())
}

fn num(tag: &str, name: &str) -> f64 {
    attr(tag, name).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{name} of {tag}"))
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

enum Item {
    Text(TextBox),
    Polyline {
        color: String,
        opacity: f64,
        points: Vec<(f64, f64)>,
    },
    /// A circle, or a filled box (a bar chart's legend sample): a dot either way.
    Circle {
        color: String,
        x: f64,
        y: f64,
    },
    LegendBox {
        rect: (f64, f64, f64, f64),
    },
    Other,
}

impl Svg {
    pub fn parse(svg: &str) -> Svg {
        let font = FontRef::try_from_slice(include_bytes!("../../../assets/fonts/DejaVuSans.ttf")).unwrap();
        let upem = font.units_per_em().unwrap();
        let head = &svg[svg.find("<svg").unwrap()..];
        let head = &head[..head.find('>').unwrap()];
        let (width, height) = (num(head, "width"), num(head, "height"));
        let mut items = Vec::new();
        let mut rest = svg;
        while let Some(start) = rest.find('<') {
            rest = &rest[start..];
            let end = rest.find('>').unwrap();
            let tag = &rest[..=end];
            rest = &rest[end + 1..];
            let name: String = tag[1..].chars().take_while(|c| c.is_ascii_alphabetic()).collect();
            items.push(match name.as_str() {
                "text" => {
                    let close = rest.find("</text>").unwrap();
                    let text = unescape(rest[..close].trim());
                    rest = &rest[close + 7..];
                    let size = num(tag, "font-size");
                    let (x, y) = (num(tag, "x"), num(tag, "y"));
                    let advance: f64 = text
                        .chars()
                        .map(|c| f64::from(font.h_advance_unscaled(font.glyph_id(c))) / f64::from(upem) * size)
                        .sum();
                    let ex = 1120.0 / 2048.0 * size;
                    let baseline = y + match attr(tag, "dy").as_deref() {
                        Some("0.76em") => 0.76 * size,
                        Some("0.5ex") => 0.5 * ex,
                        Some("-0.5ex") => -0.5 * ex,
                        other => panic!("dy {other:?}"),
                    };
                    let anchor = attr(tag, "text-anchor").unwrap();
                    let left = x - match anchor.as_str() {
                        "start" => 0.0,
                        "middle" => advance / 2.0,
                        _ => advance,
                    };
                    // Ascent and descent of DejaVu Sans: 1901 and 483 of 2048 units.
                    let (top, bottom) = (baseline - 0.928 * size, baseline + 0.236 * size);
                    let rect = match attr(tag, "transform") {
                        None => (left, top, left + advance, bottom),
                        Some(t) => {
                            assert!(t.starts_with("rotate(270,"), "{t}");
                            // rotate(270) about (x, y): (dx, dy) -> (dy, -dx).
                            let (a, b) = ((left - x, top - y), (left + advance - x, bottom - y));
                            (x + a.1.min(b.1), y - a.0.max(b.0), x + a.1.max(b.1), y - a.0.min(b.0))
                        }
                    };
                    Item::Text(TextBox { text, anchor, x, y, rect })
                }
                "polyline" => Item::Polyline {
                    color: attr(tag, "stroke").unwrap(),
                    opacity: num(tag, "opacity"),
                    points: attr(tag, "points")
                        .unwrap()
                        .split_whitespace()
                        .map(|p| {
                            let (a, b) = p.split_once(',').unwrap();
                            (a.parse().unwrap(), b.parse().unwrap())
                        })
                        .collect(),
                },
                "circle" => Item::Circle { color: attr(tag, "fill").unwrap(), x: num(tag, "cx"), y: num(tag, "cy") },
                "rect" if attr(tag, "stroke").as_deref() == Some("#787878") => {
                    let (x, y) = (num(tag, "x"), num(tag, "y"));
                    Item::LegendBox { rect: (x, y, x + num(tag, "width"), y + num(tag, "height")) }
                }
                "rect" if attr(tag, "fill").is_some_and(|f| f != "none" && f != "#FFFFFF") => Item::Circle {
                    color: attr(tag, "fill").unwrap(),
                    x: num(tag, "x") + num(tag, "width") / 2.0,
                    y: num(tag, "y") + num(tag, "height") / 2.0,
                },
                _ => Item::Other,
            });
        }
        let texts: Vec<TextBox> =
            items.iter().filter_map(|i| if let Item::Text(t) = i { Some(t.clone()) } else { None }).collect();
        let points = items
            .iter()
            .flat_map(|i| if let Item::Polyline { points, .. } = i { points.clone() } else { Vec::new() })
            .collect();
        // A legend: its box, the labels inside it, then one sample per label at the label's height.
        let mut legends = Vec::new();
        for (k, item) in items.iter().enumerate() {
            let Item::LegendBox { rect } = item else { continue };
            let within =
                |x: f64, y: f64| x >= rect.0 - 1.0 && x <= rect.2 + 1.0 && y >= rect.1 - 1.0 && y <= rect.3 + 1.0;
            let mut labels: Vec<(f64, String)> = Vec::new();
            let mut rows: BTreeMap<i64, Vec<&Item>> = BTreeMap::new();
            for next in &items[k + 1..] {
                match next {
                    Item::Text(t) if within(t.x, t.y) => labels.push(((t.rect.1 + t.rect.3) / 2.0, t.text.clone())),
                    Item::Polyline { points, .. } if points.iter().all(|&(x, y)| within(x, y)) => {
                        rows.entry(points[0].1.round() as i64).or_default().push(next)
                    }
                    Item::Circle { x, y, .. } if within(*x, *y) => rows.entry(y.round() as i64).or_default().push(next),
                    Item::LegendBox { .. } => break,
                    _ => {}
                }
            }
            let entries = labels
                .iter()
                .map(|(y, label)| {
                    let (_, parts) = rows
                        .iter()
                        .min_by(|a, b| (*a.0 as f64 - y).abs().total_cmp(&(*b.0 as f64 - y).abs()))
                        .unwrap_or_else(|| panic!("no sample for {label:?}"));
                    let mut segments: Vec<(f64, f64)> = Vec::new();
                    let mut sample = Sample { color: String::new(), dashed: false, line: false, dot: false };
                    for part in parts {
                        match part {
                            Item::Polyline { color, opacity, points } if *opacity > 0.0 => {
                                sample.color = color.clone();
                                sample.line = true;
                                segments.push((points[0].0, points[points.len() - 1].0));
                            }
                            Item::Circle { color, .. } => {
                                sample.dot = true;
                                if sample.color.is_empty() {
                                    sample.color = color.clone();
                                }
                            }
                            _ => {}
                        }
                    }
                    segments.sort_by(|a, b| a.0.total_cmp(&b.0));
                    sample.dashed = segments.windows(2).any(|w| w[1].0 > w[0].1 + 0.5);
                    (label.clone(), sample)
                })
                .collect();
            legends.push(entries);
        }
        Svg { width, height, texts, points, legends }
    }

    /// Texts that reach outside the canvas (by more than half a pixel).
    pub fn texts_outside(&self) -> Vec<&TextBox> {
        self.texts
            .iter()
            .filter(|t| {
                t.rect.0 < -0.5 || t.rect.1 < -0.5 || t.rect.2 > self.width + 0.5 || t.rect.3 > self.height + 0.5
            })
            .collect()
    }

    /// Pairs of texts whose boxes overlap by more than a pixel each way.
    pub fn overlapping_texts(&self) -> Vec<(&TextBox, &TextBox)> {
        let mut out = Vec::new();
        for (i, a) in self.texts.iter().enumerate() {
            for b in &self.texts[i + 1..] {
                let dx = a.rect.2.min(b.rect.2) - a.rect.0.max(b.rect.0);
                let dy = a.rect.3.min(b.rect.3) - a.rect.1.max(b.rect.1);
                if dx > 1.0 && dy > 1.0 {
                    out.push((a, b));
                }
            }
        }
        out
    }
}
