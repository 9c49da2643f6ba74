//! Keys → actions, and the operator commands the dashboard sends. E-stop and quit work in every
//! screen (menu open or not, node connected or not).

use super::state::FaultMenu;
use super::targets;
use bus::catalog::{FaultKind, ParsedTarget};
use bus::wire::HmiRequest;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    Quit,
    Send(Operator),
    /// Open the fault menu, or close it when open.
    ToggleMenu,
    CloseMenu,
    MenuUp,
    MenuDown,
    /// The next (1) or previous (−1) target of the selected fault.
    Target(isize),
    /// Move a chain fault's point by this many steps.
    Position(i8),
}

/// A command to the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operator {
    Start,
    Stop,
    EStop,
    Reset,
    /// Inject with the catalogue's default magnitude, now, until cleared, at the target (`None`:
    /// the default, every drive).
    Inject(FaultKind, Option<ParsedTarget>),
    Clear(FaultKind),
}

impl Operator {
    /// The name the verdict line uses (as the `scraper-hmi` command would be spelt).
    pub fn name(self) -> String {
        match self {
            Self::Start => "start".into(),
            Self::Stop => "stop".into(),
            Self::EStop => "estop".into(),
            Self::Reset => "reset".into(),
            Self::Inject(k, t) => format!("fault inject {k}{}", targets::suffix(k.info(), t)),
            Self::Clear(k) => format!("fault clear {k}"),
        }
    }

    pub fn request(self) -> HmiRequest {
        match self {
            Self::Start => HmiRequest::start(),
            Self::Stop => HmiRequest::stop(),
            Self::EStop => HmiRequest::estop(),
            Self::Reset => HmiRequest::reset(),
            Self::Inject(k, t) => {
                let r = HmiRequest::inject_fault(k, None, 0, 0);
                match t {
                    Some(ParsedTarget::Drives(mask)) => r.on_drives(mask),
                    Some(ParsedTarget::Other(t)) => r.at_target(&t),
                    None => r,
                }
            }
            Self::Clear(k) => HmiRequest::clear_fault(Some(k)),
        }
    }
}

/// The action of a key press (None for releases and unbound keys).
pub fn action_for(key: KeyEvent, menu: &FaultMenu) -> Option<Action> {
    if key.kind != KeyEventKind::Press {
        return None;
    }
    if key.modifiers.contains(KeyModifiers::CONTROL) {
        return matches!(key.code, KeyCode::Char('c')).then_some(Action::Quit);
    }
    let always = match key.code {
        KeyCode::Char('q') => Some(Action::Quit),
        KeyCode::Char('e') => Some(Action::Send(Operator::EStop)),
        KeyCode::Char('s') => Some(Action::Send(Operator::Start)),
        KeyCode::Char('t') => Some(Action::Send(Operator::Stop)),
        KeyCode::Char('r') => Some(Action::Send(Operator::Reset)),
        KeyCode::Char('f') => Some(Action::ToggleMenu),
        _ => None,
    };
    if always.is_some() || !menu.open {
        return always;
    }
    match key.code {
        KeyCode::Up | KeyCode::Char('k') => Some(Action::MenuUp),
        KeyCode::Down | KeyCode::Char('j') => Some(Action::MenuDown),
        KeyCode::Right | KeyCode::Char('l') => Some(Action::Target(1)),
        KeyCode::Left | KeyCode::Char('h') => Some(Action::Target(-1)),
        KeyCode::Char('+') => Some(Action::Position(1)),
        KeyCode::Char('-') => Some(Action::Position(-1)),
        KeyCode::Enter => Some(Action::Send(Operator::Inject(menu.selected_kind(), menu.selected_target()))),
        KeyCode::Char('c') => Some(Action::Send(Operator::Clear(menu.selected_kind()))),
        KeyCode::Esc => Some(Action::CloseMenu),
        _ => None,
    }
}

/// Applies an action that only changes the menu; returns the rest for the caller.
pub fn apply_to_menu(menu: &mut FaultMenu, action: Action) -> Option<Action> {
    match action {
        Action::ToggleMenu => menu.open = !menu.open,
        Action::CloseMenu => menu.open = false,
        Action::MenuUp => menu.up(),
        Action::MenuDown => menu.down(),
        Action::Target(step) => menu.cycle_target(step),
        Action::Position(steps) => menu.move_position(steps.into()),
        other => return Some(other),
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::wire::{HMI_CLEAR_FAULT, HMI_ESTOP, HMI_FLAG_DEFAULT_MAGNITUDE, HMI_INJECT_FAULT};

    fn press(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn menu_keys_act_only_while_the_menu_is_open() {
        let mut menu = FaultMenu::default();
        assert_eq!(action_for(press(KeyCode::Enter), &menu), None);
        assert_eq!(apply_to_menu(&mut menu, Action::ToggleMenu), None);
        assert!(menu.open);
        for _ in 0..5 {
            let a = action_for(press(KeyCode::Down), &menu).unwrap();
            assert_eq!(apply_to_menu(&mut menu, a), None);
        }
        assert_eq!(
            action_for(press(KeyCode::Enter), &menu),
            Some(Action::Send(Operator::Inject(FaultKind::VnTransducer, None)))
        );
        assert_eq!(
            action_for(press(KeyCode::Char('c')), &menu),
            Some(Action::Send(Operator::Clear(FaultKind::VnTransducer)))
        );
        assert_eq!(action_for(press(KeyCode::Char('e')), &menu), Some(Action::Send(Operator::EStop)));
        assert_eq!(action_for(press(KeyCode::Esc), &menu), Some(Action::CloseMenu));
    }

    #[test]
    fn quit_by_q_or_ctrl_c() {
        let menu = FaultMenu::default();
        assert_eq!(action_for(press(KeyCode::Char('q')), &menu), Some(Action::Quit));
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(action_for(ctrl_c, &menu), Some(Action::Quit));
    }

    #[test]
    fn requests_carry_the_kind_and_default_magnitude() {
        assert_eq!(Operator::EStop.request().kind, HMI_ESTOP);
        let r = Operator::Inject(FaultKind::MaterialOverload, None).request();
        assert_eq!((r.kind, r.u64_args[0], r.flags & HMI_FLAG_DEFAULT_MAGNITUDE), (HMI_INJECT_FAULT, 3, 1));
        assert_eq!(Operator::Clear(FaultKind::MaterialOverload).request().kind, HMI_CLEAR_FAULT);
        assert_eq!(Operator::Inject(FaultKind::MaterialOverload, None).name(), "fault inject U3");
    }

    #[test]
    fn the_menu_sends_the_chosen_target() {
        use bus::wire::{HMI_CHANNEL_SHIFT, HMI_DRIVE_MASK_SHIFT};
        let mut menu = FaultMenu { open: true, ..Default::default() };
        while menu.selected_kind() != FaultKind::ContactorWelded {
            menu.down();
        }
        for key in [KeyCode::Right, KeyCode::Right, KeyCode::Right, KeyCode::Left] {
            let a = action_for(press(key), &menu).unwrap();
            assert_eq!(apply_to_menu(&mut menu, a), None);
        }
        let Some(Action::Send(op)) = action_for(press(KeyCode::Enter), &menu) else { panic!("no send") };
        assert_eq!(op.name(), "fault inject KW:d1");
        assert_eq!((op.request().flags >> HMI_DRIVE_MASK_SHIFT) & 0xff, 0b010);
        while menu.selected_kind() != FaultKind::SensorBias {
            menu.down();
        }
        let a = action_for(press(KeyCode::Char('l')), &menu).unwrap();
        apply_to_menu(&mut menu, a);
        let Some(Action::Send(op)) = action_for(press(KeyCode::Enter), &menu) else { panic!("no send") };
        assert_eq!(op.name(), format!("fault inject TB:{}", bus::catalog::CHANNEL_NAMES[1]));
        assert_eq!((op.request().flags >> HMI_CHANNEL_SHIFT) & 0xf, 2);
        while menu.selected_kind() != FaultKind::ChainBreak {
            menu.down();
        }
        for key in [KeyCode::Char('+'), KeyCode::Char('+'), KeyCode::Char('-')] {
            let a = action_for(press(key), &menu).unwrap();
            apply_to_menu(&mut menu, a);
        }
        let Some(Action::Send(op)) = action_for(press(KeyCode::Enter), &menu) else { panic!("no send") };
        assert_eq!(op.name(), "fault inject CB:upper:110m");
        assert_eq!(op.request().f64_args[1], 110.0);
    }
}
