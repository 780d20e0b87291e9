//! The paper's figures, drawn with plotters into PNG and SVG with an embedded font.
