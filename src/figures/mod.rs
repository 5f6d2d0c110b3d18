//! Pictures: the orbit camera (the page's view and the docs' renders), the CPU renderer of film
//! strips and contact sheets (native only: `render`, `sheets`) and SVG line charts.

pub mod camera;
pub mod plot;
native! {
    pub mod render;
    pub mod sheets;
}
