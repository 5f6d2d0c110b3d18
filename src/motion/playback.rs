//! The playhead: time, play/pause, loop, speed, frame stepping. Pure state, no UI.

/// Playback speeds offered in the UI.
pub const SPEEDS: [f32; 5] = [0.25, 0.5, 1.0, 1.5, 2.0];

#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    /// Seconds from the clip's first frame.
    pub time: f32,
    pub playing: bool,
    pub looping: bool,
    pub speed: f32,
}

impl Default for Playback {
    fn default() -> Self {
        Playback { time: 0.0, playing: true, looping: true, speed: 1.0 }
    }
}

impl Playback {
    /// Moves the playhead by `dt` wall-clock seconds of a clip lasting `duration` seconds.
    pub fn advance(&mut self, dt: f32, duration: f32) {
        if !self.playing || duration <= 0.0 {
            return;
        }
        self.time += dt * self.speed;
        if self.time > duration {
            if self.looping {
                self.time %= duration;
            } else {
                self.time = duration;
                self.playing = false;
            }
        }
    }

    /// Nearest frame to the playhead.
    pub fn frame(&self, fps: f32) -> usize {
        (self.time * fps).round().max(0.0) as usize
    }

    pub fn seek(&mut self, time: f32, duration: f32) {
        self.time = if time.is_finite() { time.clamp(0.0, duration.max(0.0)) } else { 0.0 };
    }

    pub fn seek_frame(&mut self, frame: usize, fps: f32, duration: f32) {
        self.seek(frame as f32 / fps, duration);
    }

    /// One frame back or forward; pauses, as a scrubbing hand would.
    pub fn step(&mut self, frames: i64, fps: f32, duration: f32) {
        self.playing = false;
        let f = (self.frame(fps) as i64 + frames).max(0) as usize;
        self.seek_frame(f, fps, duration);
    }

    /// Starting from the end of a clip that does not loop begins it again.
    pub fn play(&mut self, duration: f32) {
        if !self.looping && self.time >= duration {
            self.time = 0.0;
        }
        self.playing = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loops_and_stops() {
        let mut p = Playback::default();
        p.advance(2.5, 2.0);
        assert!((p.time - 0.5).abs() < 1e-6 && p.playing);
        p.looping = false;
        p.advance(3.0, 2.0);
        assert_eq!(p.time, 2.0);
        assert!(!p.playing);
        p.play(2.0);
        assert_eq!(p.time, 0.0);
    }

    #[test]
    fn speed_pause_and_steps() {
        let mut p = Playback { speed: 0.5, ..Default::default() };
        p.advance(1.0, 10.0);
        assert!((p.time - 0.5).abs() < 1e-6);
        p.playing = false;
        p.advance(1.0, 10.0);
        assert!((p.time - 0.5).abs() < 1e-6);
        p.step(1, 30.0, 10.0);
        assert_eq!(p.frame(30.0), 16);
        p.step(-100, 30.0, 10.0);
        assert_eq!(p.frame(30.0), 0);
        p.seek(99.0, 10.0);
        assert_eq!(p.time, 10.0);
        p.seek(f32::NAN, 10.0);
        assert_eq!(p.time, 0.0);
    }
}
