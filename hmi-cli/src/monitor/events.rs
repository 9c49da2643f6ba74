//! Keys → actions, and the operator commands the dashboard sends. E-stop and quit work in every
//! screen (menu open or not, node connected or not).

use super::state::FaultMenu;
use bus::catalog::FaultKind;
use bus::wire::HmiRequest;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Quit,
    Send(Operator),
    /// Open the fault menu, or close it when open.
    ToggleMenu,
    CloseMenu,
    MenuUp,
    MenuDown,
}

/// A command to the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operator {
    Start,
    Stop,
    EStop,
    Reset,
    /// Inject with the catalogue's default magnitude, now, until cleared.
    Inject(FaultKind),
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
            Self::Inject(k) => format!("fault inject {k}"),
            Self::Clear(k) => format!("fault clear {k}"),
        }
    }

    pub fn request(self) -> HmiRequest {
        match self {
            Self::Start => HmiRequest::start(),
            Self::Stop => HmiRequest::stop(),
            Self::EStop => HmiRequest::estop(),
            Self::Reset => HmiRequest::reset(),
            Self::Inject(k) => HmiRequest::inject_fault(k, None, 0, 0),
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
        KeyCode::Enter => Some(Action::Send(Operator::Inject(menu.selected_kind()))),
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
            Some(Action::Send(Operator::Inject(FaultKind::VnTransducer)))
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
        let r = Operator::Inject(FaultKind::MaterialOverload).request();
        assert_eq!((r.kind, r.u64_args[0], r.flags & HMI_FLAG_DEFAULT_MAGNITUDE), (HMI_INJECT_FAULT, 3, 1));
        assert_eq!(Operator::Clear(FaultKind::MaterialOverload).request().kind, HMI_CLEAR_FAULT);
        assert_eq!(Operator::Inject(FaultKind::MaterialOverload).name(), "fault inject U3");
    }
}
